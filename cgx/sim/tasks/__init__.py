"""cgx.sim.tasks."""
