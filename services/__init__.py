"""The syrepoe services, one package each."""
