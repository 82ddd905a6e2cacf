"""The env's managers, one job each (Isaac Lab / mjlab style): derived state, observations,
resets and randomisation, episode statistics, checkpoints. Each is a set of functions of the env
(``cgx.sim.vec_env.CgxVecEnv``), which holds the buffers and runs the step."""
