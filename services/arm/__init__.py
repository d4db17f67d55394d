"""The arm service: executes place and push actions in a world backend."""
