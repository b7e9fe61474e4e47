"""One module per effect (``renderer/effects/<name>.py``), found through ``registry``."""
