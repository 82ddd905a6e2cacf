"""cgx.experiments."""
