"""The perception service: camera frames in, object poses in the shelf frame out."""
