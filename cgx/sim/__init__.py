"""cgx.sim."""
