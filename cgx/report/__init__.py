"""cgx.report."""
