"""Image + AHRS prior + camera -> horizon estimate. Never imports ``render``."""
