# What a task of your own adds to experiments.yaml: its name under tasks: and the factory that
# builds its env ("module:function", imported when an env is built; here tests/own_task is on the
# Python path). The other keys are the usual task settings; no asset sets are needed.
tasks:
  cylinder_push:
    factory: cylinder_task:make_env
    episode_length_s: 2.0
