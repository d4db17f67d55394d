"""Code every syrepoe service uses: message types, validation, SWI-Prolog set-up."""
