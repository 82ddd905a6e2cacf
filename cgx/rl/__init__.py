"""cgx.rl."""
