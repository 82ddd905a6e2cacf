"""cgx.sim.mdp."""
