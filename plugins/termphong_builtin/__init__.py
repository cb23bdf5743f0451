"""termphong's built-in shading models, registered through entry points like any plugin."""
