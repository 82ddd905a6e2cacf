# cgx experiment configuration. Every key is validated (cgx/config.py); override any of them on the
# command line with --set a.b=c. The paper's own numbers, beside cgx's: reports/README.md; the code's layers: docs/design.md.

assets:
  out: assets
  sets:
    boxes:
      count: 8
      seed: 0
      size_x: [0.30, 0.50]
      size_y: [0.30, 0.50]
      size_z: [0.30, 0.50]
      mass: [2.0, 4.0]          # the paper's object-mass randomisation range (kg)
    chairs-procedural:          # the paper's procedural chair ranges (m)
      count: 100
      seed: 1
      ranges:
        height: [0.70, 1.10]
        seat_height: [0.35, 0.55]
        seat_width: [0.40, 0.60]
        seat_depth: [0.40, 0.60]
        seat_thickness: [0.02, 0.05]
        backrest_thickness: [0.02, 0.05]
        leg_section: [0.03, 0.06]
      mass: [2.0, 4.0]
    chairs-ikea-style:          # 15 IKEA-style parametric models (paper: 15 IKEA chairs)
      count: 15
      seed: 2
      families: [adde, sandsberg, vihals, lovbacken]
      mass: [2.0, 4.0]
    dishwasher:
      count: 1
      seed: 3
      door_stiffness: 15.0      # N m/rad, preloaded spring keeps the door shut (gravity opens it)
      door_damping: 2.0
      door_mass: 3.0
  contacts:
    count: 25                   # the paper samples 25 candidates per object
    seed: 0
    height_band: [0.15, 1.0]    # reachable heights (m); below 0.15 m the hook-height penalty (-5000) dominates

tasks:
  # A task's terms are declared in its task file (cgx/sim/tasks/*.py); any of them changes here by
  # path, checked against the task's own names (`cgx config --task box_push` prints them all):
  #   rewards.<term>.weight | group | params.<p>   e.g. rewards.object_velocity_to_goal.params.max_speed: 0.3
  #   terminations.<term>.enabled | params.<p>     base_contact, object_tipped (max_tilt_deg)
  #   events.<term>.params.<p>                     reset_object, reset_robot, randomize_friction, randomize_mass
  #   outcome_rules.<p>, sim.<p>                   success_radius, min_displacement; episode_length_s, substeps
  # The options below are shorthands for such paths (cgx.sim.tasks.spec.SHORTHANDS; why they exist:
  # reports/tuning.md):
  #   friction           events.randomize_friction.params.range (null: the paper's [0.2, 1.5]). MuJoCo
  #                      uses the larger friction of a contact pair (PhysX/Isaac Lab averages by default),
  #                      and a box of width w pushed at height h tips before it slides when h > w / (2 mu):
  #                      with mu up to 1.5 most pushes tip a 0.3 m box.
  #   position_tracking  relative: rewards.object_position_tracking.params.relative (tanh(d0) - tanh(d):
  #                      no alive bonus); absolute: the paper's 1 - tanh(d)
  #   failure_penalty    rewards.failure_termination.weight = -penalty / 0.02 (task reward -penalty on the
  #                      step an episode fails: collision or tipover)
  #   robot_start        behind: events.reset_robot.params.behind_deg = robot_start_deg (the robot within
  #                      +-deg of the object's far side from the goal); around: any bearing
  #   contact_sharp_std  rewards.ee_contact_tracking.params.sharp_std: the mean of exp(-d / 0.5) and
  #                      exp(-d / s), which peaks on the candidates instead of their centre
  #   object_speed_cap   rewards.object_velocity_to_goal.params.max_speed (null: 1 m/s)
  #   substeps           sim.substeps (null: 4 physics steps of 0.005 s a 0.02 s control step; 2 halves
  #                      the physics cost and is another simulation)
  #   base_contact       penalise: terminations.base_contact.enabled false and rewards.base_contact.weight
  #                      = -base_contact_penalty / 0.02 (null penalty: 1.0)
  box_push:
    sets: [boxes]
    episode_length_s: 20.0
    goal_radius: 2.0            # goals uniform in a 2 m disk around the object (paper)
    friction: [0.2, 0.6]
    failure_penalty: 1.0
  chair_transport:
    sets: [chairs-procedural, chairs-ikea-style]   # paper: 100 procedural + 15 IKEA chairs
    episode_length_s: 20.0
    goal_radius: 2.0
    friction: [0.2, 0.6]        # as box_push (MuJoCo's max-friction pair rule; a tall chair tips sooner)
    failure_penalty: 1.0
  dishwasher_open:
    sets: [dishwasher]
    episode_length_s: 10.0
    goal_radius: 0.0

methods: [ppo, ppo+ws, mc, mc+ws, mc+ws-noexp]

# The reward-group weights every method's schedule is built from (the paper's, Table I). The method
# decides the shape: ppo and mc keep `initial` throughout; ppo+ws, mc+ws and mc+ws-noexp go linearly
# from `initial` to `final` over `window` (fractions of the run; null: 1/3 to 2/3, the paper's
# 5k..10k of 15k updates). An ablation may change them for every method at once (exploration-led).
weights:
  initial: {task: 0.75, exploration: 0.10, regularisation: 0.15}
  final: {task: 0.75, exploration: 0.01, regularisation: 0.24}
  window: null

profiles:
  paper:                        # the paper's settings (GPU scale)
    num_envs: 4096
    num_steps_per_env: 24
    updates: 15000
    network: lstm
    hidden_dims: [256, 128, 64]
    rnn_hidden_dim: 256
    learning_rate: 1.0e-4
    save_interval: 500
    eval_episodes: 1000
    backend: warp               # MuJoCo Warp (pip install -e '.[gpu]'), 4096 worlds on one GPU
    device: cuda
  cpu:                          # a 2-core machine, well under an hour a run
    num_envs: 512               # 1024 envs ran ~1.5x more samples/s than 256 (the learner's fixed cost)
    num_steps_per_env: 24
    updates: 600
    network: mlp
    hidden_dims: [256, 128, 64]
    learning_rate: 1.0e-4
    save_interval: 50
    eval_episodes: 200
    torch_threads: 1            # per run; cgx run trains cores // torch_threads runs at once. On 2 cores
    sim_threads: 1              # two 1-thread box runs took 39.8 and 47.7 min a pair, one 2-thread run
                                # alone 33.0 min: 1.66x and 1.38x the runs an hour. A lone run is faster
                                # at 2 (reports/tuning.md, eighth pass; runs 1-33 and 38 used 2 threads)
    # Learner settings the paper leaves open (reports/tuning.md, points 2 and 8):
    init_std: 0.3               # rsl_rl's 1.0 flails the arm over its whole range at 50 Hz
    actor_output_init_gain: 0.01  # the untrained policy stands still (no seed-dependent drift)
    terminal_bootstrap_groups: [task, regularisation]  # multi-critic: a failure costs failure_penalty, not the rest of each stream
  smoke:                        # seconds: tests and the demo
    num_envs: 16
    num_steps_per_env: 8
    updates: 4
    network: mlp
    hidden_dims: [32, 32]
    learning_rate: 1.0e-4
    save_interval: 2
    eval_episodes: 4

profile: cpu
seeds: 5

evaluation:                     # episodes per run: profiles.<name>.eval_episodes
  deterministic: true           # mean action; --stochastic samples
  also_stochastic: true         # cgx run evaluates with sampled actions too (the reports' --stochastic)
  seed_offset: 10000

paths:
  runs: runs
  db: results.sqlite
  reports: reports

# Named report selections: which runs each committed report folder shows (`cgx report all` writes
# every one into paths.reports/<folder>; `--selection NAME` one). `headline` opens the results page
# (reports/README.md) and is written to the reports folder itself. `variants` as `cgx report
# --variant` (METHOD=VARIANT: that method from VARIANT alone); `labels` maps a variant to the short
# label figures show after the method ("": the method alone, the setting named in the heading).
selections:
  headline:
    # One setting for every method but MC, with no head bootstrapped at failures (the paper's
    # maths; a scalar critic has none), and the paper's MC at its fixed weights.
    description: "box pushing: capped-no-failure-bootstrap for every method, the paper's MC (paper-mc-capped)"
    tasks: [box_push]
    variants: [capped-no-failure-bootstrap, mc=paper-mc-capped]
    reports: [fig5, fig5-stacked, table, runs, stats, schedule, curves]
    labels: {capped-no-failure-bootstrap: "", paper-mc-capped: ""}
  headline-sampled:
    description: "the headline's runs, evaluated with sampled actions"
    tasks: [box_push]
    variants: [capped-no-failure-bootstrap, mc=paper-mc-capped]
    stochastic: true
    reports: [fig5, table]
    labels: {capped-no-failure-bootstrap: "", paper-mc-capped: ""}
  capped:
    description: "box pushing at exploration-led-capped (the multi-critic methods bootstrap task and regularisation at failures)"
    tasks: [box_push]
    variants: [exploration-led-capped]
    reports: [fig5, stats, runs]
    labels: {exploration-led-capped: ""}
  capped-sampled:
    description: "the same runs, evaluated with sampled actions"
    tasks: [box_push]
    variants: [exploration-led-capped]
    stochastic: true
    reports: [fig5, table]
    labels: {exploration-led-capped: ""}
  chair:
    # A scalar critic has no head to bootstrap, so PPO and PPO+WS at chair-sharp-contact train the
    # numbers they would at chair-sharp-no-failure-bootstrap (another config hash, the same runs).
    description: "chair transport: the multi-critic methods at chair-sharp-no-failure-bootstrap, PPO and PPO+WS from chair-sharp-contact"
    tasks: [chair_transport]
    variants: [chair-sharp-no-failure-bootstrap, ppo=chair-sharp-contact, ppo+ws=chair-sharp-contact]
    reports: [fig5, table, runs, stats]
    labels: {chair-sharp-no-failure-bootstrap: "", chair-sharp-contact: ""}
  chair-contact:
    description: "chair transport at chair-sharp-contact (the multi-critic methods bootstrap task and regularisation at failures)"
    tasks: [chair_transport]
    variants: [chair-sharp-contact]
    reports: [fig5, table, runs, stats]
    labels: {chair-sharp-contact: ""}
  chair-long:
    description: "chair transport at chair-sharp-no-failure-bootstrap-long (2400 updates)"
    tasks: [chair_transport]
    variants: [chair-sharp-no-failure-bootstrap-long]
    reports: [fig5, table, runs, stats]
    labels: {chair-sharp-no-failure-bootstrap-long: ""}
  paper-weights:
    description: "box pushing, every method at the paper's weights and the cpu profile's 600 updates (no ablation)"
    tasks: [box_push]
    variants: [none]
    reports: [fig5, table, runs]
  paper-penalise:
    description: "box pushing at the paper's weights and window, std clamped, no failure bootstrap, base contact penalised"
    tasks: [box_push]
    variants: [paper-penalise]
    reports: [fig5, table, runs, course]
    labels: {paper-penalise: ""}
  paper-schedule-15k:
    description: "box pushing, MC+WS at the paper's weights and window in updates (15000): each run's course"
    tasks: [box_push]
    variants: [paper-schedule-15k]
    methods: [mc+ws]
    reports: [course]
  dishwasher:
    description: "dishwasher opening at dishwasher-capped: success, the door angle reached, arm joints near their limits"
    tasks: [dishwasher_open]
    variants: [dishwasher-capped]
    methods: [mc+ws, ppo]
    reports: [dishwasher, table, runs]
    labels: {dishwasher-capped: ""}
  candidates:
    # The paper's contact-candidate questions on chairs, MC+WS alone: 5, 25 (the base) and 100
    # grasp candidates, and 25 sampled uniformly on the surface; the curves show how soon each
    # discovers contact.
    description: "chair transport, MC+WS at chair-sharp-no-failure-bootstrap with 5, 25 or 100 grasp candidates, or 25 uniform ones"
    tasks: [chair_transport]
    variants: [chair-sharp-no-failure-bootstrap, chair-contacts-5, chair-contacts-100, chair-candidates-uniform]
    methods: [mc+ws]
    reports: [fig5, table, runs, curves]
    labels: {chair-contacts-5: "5", chair-sharp-no-failure-bootstrap: "25", chair-contacts-100: "100", chair-candidates-uniform: "25 uniform"}
  box-window:
    description: "box pushing, MC+WS at capped-no-failure-bootstrap with the handover at updates 150..450 (the base), 60..240, 300..600, or at once at 300"
    tasks: [box_push]
    variants: [capped-no-failure-bootstrap, box-window-early, box-window-late, box-window-step]
    methods: [mc+ws]
    reports: [fig5, table, runs, curves, schedule]
    labels: {box-window-early: "60-240", capped-no-failure-bootstrap: "150-450", box-window-late: "300-600", box-window-step: "step 300"}

ablations:
  # The paper's own questions, each a variant of a method (a run's identity includes its variant:
  # runs/<task>/<method>/<variant>/seed<k>, and the `variant` column in the store).
  # `cgx run --ablation NAME`; `cgx run --set KEY=a,b,c` makes ad-hoc variants the same way.
  # `method` may be a list: the variant of each of those methods (runs/<task>/<method>/<name>/seed<k>).
  # Keys under `method.` go to the learner's train cfg (cgx.rl.methods.build_train_cfg overrides).
  # Contact-candidate variants use their own asset folder (cgx run builds it when missing).
  # The paper's 25 candidates is plain mc+ws: compare contacts-5 / contacts-100 against it.
  contacts-5:
    method: mc+ws
    description: 5 contact candidates per object (paper - too few, the policy over-tracks them)
    set: {assets.contacts.count: 5, assets.out: assets/contacts-5}
  contacts-100:
    method: mc+ws
    description: 100 contact candidates per object (paper - exploration degenerates toward uniform sampling)
    set: {assets.contacts.count: 100, assets.out: assets/contacts-100}
  candidates-uniform:
    method: mc+ws
    description: chairs with candidates by uniform surface sampling instead of the grasp-candidate algorithm
    tasks: [chair_transport]
    set: {assets.contacts.source: uniform, assets.out: assets/contacts-uniform}
  schedule-early:
    method: mc+ws
    description: weight schedule window at 10%-40% of the run (paper - 1/3 to 2/3)
    set:
      method.algorithm.group_schedules.exploration.start: 0.1
      method.algorithm.group_schedules.exploration.end: 0.4
      method.algorithm.group_schedules.regularisation.start: 0.1
      method.algorithm.group_schedules.regularisation.end: 0.4
  schedule-late:
    method: mc+ws
    description: weight schedule window at 60%-90% of the run
    set:
      method.algorithm.group_schedules.exploration.start: 0.6
      method.algorithm.group_schedules.exploration.end: 0.9
      method.algorithm.group_schedules.regularisation.start: 0.6
      method.algorithm.group_schedules.regularisation.end: 0.9
  schedule-step:
    method: mc+ws
    description: the weights switch at once at half the run (a zero-length window)
    set:
      method.algorithm.group_schedules.exploration.start: 0.5
      method.algorithm.group_schedules.exploration.end: 0.5
      method.algorithm.group_schedules.regularisation.start: 0.5
      method.algorithm.group_schedules.regularisation.end: 0.5
  adv-raw:
    method: mc+ws
    description: mix the heads' raw advantages (no per-head normalisation; equals single-critic GAE on the weighted reward)
    set: {method.algorithm.advantage_mix: raw}
  exploration-led:
    # The cpu profile's comparison (reports/tuning.md, third pass): at the paper's weights no method
    # learns within this budget, so every method gets exploration-led weights, each in its own shape:
    # ppo and mc keep the initial weights throughout, the +ws methods hand over to the task over
    # updates 150..450 of 900 (mc+ws-noexp: the same without the exploration group).
    method: [mc+ws, ppo+ws, mc+ws-noexp, mc, ppo]
    description: "not the paper's weights: task 0.1 -> 0.75, exploration 0.75 -> 0.01 (window 1/6..1/2), 900 updates"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.window: [0.16666666666666666, 0.5]
      profiles.cpu.updates: 900
  exploration-led-capped:
    # exploration-led with the actor's action std clamped to [0.1, 0.2] and 1200 updates (the
    # handover still at updates 150..450). Without the clamp the std grows from 0.2 to 0.5 once the
    # task head leads and training success falls back (reports/tuning.md, fourth pass). In effect
    # the std is fixed at 0.2: it starts at 0.3 (init_std), above the clamp, which passes no
    # gradient, so it never moves (every capped run logs 0.2 at every update; sixth pass).
    method: [mc+ws, ppo+ws, mc+ws-noexp, mc, ppo]
    description: "not the paper's weights: exploration-led, action std clamped to [0.1, 0.2], window updates 150..450 of 1200"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.window: [0.125, 0.375]
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
  capped-no-failure-bootstrap:
    # exploration-led-capped (the box sweep's setting) with no multi-critic head bootstrapped at a
    # collision or tipover: the paper's maths, as chair-sharp-no-failure-bootstrap is for chairs
    # (there MC+WS seed 0 went from 7.5 % to 32.0 %, run 65). The cpu profile's bootstrap of task
    # and regularisation was chosen for boxes at the paper's weights (tuning.md, second pass), not
    # at these. PPO and PPO+WS train the same numbers as at exploration-led-capped (a scalar critic
    # has no head to bootstrap; another config hash).
    method: [mc+ws, ppo+ws, mc+ws-noexp, mc, ppo]
    tasks: [box_push]
    description: "exploration-led-capped, no multi-critic head bootstrapped at failures (the paper's maths)"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.window: [0.125, 0.375]
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
      profiles.cpu.terminal_bootstrap_groups: []
  exploration-led-capped-long:
    # chairs (reports/tuning.md, fifth pass): exploration-led-capped with the exploration phase four
    # times as long. At updates 150..450 the chair runs' hook got no closer than ~0.5 m to its target
    # (boxes: 0.32 m) before the task head took over; here exploration leads until update 600 and
    # hands over by 1200 of 2400 (the 60-minute chair budget).
    method: [mc+ws, ppo+ws, mc+ws-noexp, mc, ppo]
    tasks: [chair_transport]
    description: "not the paper's weights: exploration-led-capped, window updates 600..1200 of 2400"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.window: [0.25, 0.5]
      profiles.cpu.updates: 2400
      profiles.cpu.std_range: [0.1, 0.2]
  chair-sharp-contact:
    # exploration-led-capped on chairs with a sharp exploration kernel added to the broad one:
    # the actor does not see which candidate was sampled, so with exp(-d / 0.5) alone its best
    # hook position is the candidates' centre, under the seat between the legs, where it touches
    # nothing (reports/tuning.md, fifth pass). The mean with exp(-d / 0.1) peaks on the candidates.
    method: [mc+ws, ppo+ws, mc+ws-noexp, mc, ppo]
    tasks: [chair_transport]
    description: "exploration-led-capped, exploration reward the mean of exp(-d / 0.5) and exp(-d / 0.1)"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.window: [0.125, 0.375]
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
      tasks.chair_transport.contact_sharp_std: 0.1
  chair-sharp-history:
    # chair-sharp-contact with the actor seeing its last 4 policy frames (profiles.cpu.obs_history).
    # The actor observes the chair's pose but not its velocity (privileged, critic only), so with
    # one frame it cannot tell a push that moves the chair from one that stalls on a leg; the
    # differences of 4 frames carry that. The paper's LSTM has memory; on 2 cores it costs ~60 s an
    # update (reports/tuning.md, sixth and ninth passes). Compare with run 21 (chair-sharp-contact).
    # Result, MC+WS seed 0 (run 42): 2.0 % (missed contact 59 %) against run 21's 7.5 %.
    method: [mc+ws, ppo+ws, mc+ws-noexp, mc, ppo]
    tasks: [chair_transport]
    description: "chair-sharp-contact, the actor sees its last 4 observation frames"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.window: [0.125, 0.375]
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
      profiles.cpu.obs_history: 4
      tasks.chair_transport.contact_sharp_std: 0.1
  chair-sharp-contact-long:
    # chair-sharp-contact trained twice as long (2400 updates, the 60-minute chair budget) with the
    # handover still at updates 150..450: its training success was still rising at update 1200.
    method: [mc+ws, ppo+ws, mc+ws-noexp, mc, ppo]
    tasks: [chair_transport]
    description: "chair-sharp-contact, 2400 updates (window updates 150..450)"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.window: [0.0625, 0.1875]
      profiles.cpu.updates: 2400
      profiles.cpu.std_range: [0.1, 0.2]
      tasks.chair_transport.contact_sharp_std: 0.1
  chair-sharp-anneal:
    # chair-sharp-contact-long with the action std set by a schedule instead of clamped: 0.2 (what
    # the clamp held it at: init 0.3 is above the clamp's 0.2, which passes no gradient) until
    # update 1200, then down to 0.05 by update 2160. Why: run 22 delivers 28 % of the chairs with
    # sampled actions at std 0.2 but 8.5 % with the mean action; the anneal trains the mean action
    # to act without that noise (reports/tuning.md, sixth pass).
    method: [mc+ws, ppo+ws, mc+ws-noexp, mc, ppo]
    tasks: [chair_transport]
    description: "chair-sharp-contact-long, action std 0.2 annealed to 0.05 over updates 1200..2160"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.window: [0.0625, 0.1875]
      profiles.cpu.updates: 2400
      profiles.cpu.std_schedule: {kind: linear, from: 0.2, to: 0.05, start: 0.5, end: 0.9, unit: fraction}
      tasks.chair_transport.contact_sharp_std: 0.1
  chair-sharp-anneal-08:
    # chair-sharp-anneal ending at 0.08 by update 1920: run 28 peaked at std 0.08 (26 % mean
    # action at update 2000) and lost contact below it (reports/tuning.md, sixth pass). Identical
    # to run 22 up to update 1200, like chair-sharp-anneal (reports/diagnostics/seed_from.py).
    method: [mc+ws, ppo+ws, mc+ws-noexp, mc, ppo]
    tasks: [chair_transport]
    description: "chair-sharp-contact-long, action std 0.2 annealed to 0.08 over updates 1200..1920"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.window: [0.0625, 0.1875]
      profiles.cpu.updates: 2400
      profiles.cpu.std_schedule: {kind: linear, from: 0.2, to: 0.08, start: 0.5, end: 0.8, unit: fraction}
      tasks.chair_transport.contact_sharp_std: 0.1
  chair-sharp-keep-contact:
    # chair-sharp-contact with a softer handover: exploration ends at 0.25, not 0.01, and the task
    # at 0.5 (task : exploration 2 : 1 after the window, against 75 : 1). PPO at fixed weights
    # (exploration 0.75, task 0.1: run 49) kept its hook on the chair and reached 24.5 %, while two
    # of three MC+WS seeds lost the chair once the exploration weight fell (reports/tuning.md,
    # tenth and eleventh passes). PPO and MC keep the initial weights, so for them this equals
    # chair-sharp-contact.
    method: [mc+ws, ppo+ws, mc+ws-noexp, mc, ppo]
    tasks: [chair_transport]
    description: "chair-sharp-contact, final weights task 0.5, exploration 0.25 (a softer handover)"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.final: {task: 0.5, exploration: 0.25, regularisation: 0.24}
      weights.window: [0.125, 0.375]
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
      tasks.chair_transport.contact_sharp_std: 0.1
  chair-sharp-task-share:
    # chair-sharp-contact with the task at 0.4 from the start, not 0.1. The multi-critic normalises
    # each head's advantages and mixes them by the weights, so at 0.1 : 0.75 the task head has
    # little say, while PPO scales the raw rewards, whose task terms (10 and 15 against 3) keep a
    # large share of its return: PPO at those weights reached 24.5 % (run 49), MC 1.5 % (run 56).
    # Here the task has about as much say in MC+WS from the first update (reports/tuning.md,
    # eleventh and twelfth passes).
    method: [mc+ws, ppo+ws, mc+ws-noexp, mc, ppo]
    tasks: [chair_transport]
    description: "chair-sharp-contact, initial weights task 0.4, exploration 0.75"
    set:
      weights.initial: {task: 0.4, exploration: 0.75}
      weights.window: [0.125, 0.375]
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
      tasks.chair_transport.contact_sharp_std: 0.1
  chair-sharp-matched-mix:
    # chair-sharp-contact with multi-critic weights that match the share each group has in PPO's
    # update at exploration-led weights: measured from the heads' advantage spreads (run 56,
    # reports/diagnostics/head_say.py), a raw mix gives task ~0.5, exploration ~0.05, regularisation
    # ~0.45 after update 400, and PPO+WS with that mix delivered 48 % (run 51). The handover to the
    # paper's final weights then changes little of the update, as PPO+WS's does (tuning.md, twelfth
    # pass). Not yet run.
    method: [mc+ws, ppo+ws, mc+ws-noexp, mc, ppo]
    tasks: [chair_transport]
    description: "chair-sharp-contact, initial weights task 0.5, exploration 0.1, regularisation 0.4"
    set:
      weights.initial: {task: 0.5, exploration: 0.1, regularisation: 0.4}
      weights.window: [0.125, 0.375]
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
      tasks.chair_transport.contact_sharp_std: 0.1
  chair-sharp-handover-to-mix:
    # chair-sharp-contact whose handover ends at the mix PPO+WS's update ends at, not at the paper's
    # final weights. Measured (reports/diagnostics/head_say.py): at exploration-led weights the
    # multi-critic finds the chair on seeds 0-2 (hook 0.47-0.53 m from its target at updates
    # 101-200), where a raw mix (PPO, PPO+WS) finds it on seeds 0 and 1 only; after the window, a
    # raw mix gives task ~0.5, exploration ~0.05, regularisation ~0.45, and PPO+WS with it keeps
    # the chair and delivers 48-54 % (runs 51, 52), while MC+WS at the paper's final weights (0.75,
    # 0.01, 0.24) lost the chair on 3 of 4 runs. Starting at that mix instead
    # (chair-sharp-matched-mix, run 63) never found the chair: hook 3 m off at update 300.
    method: [mc+ws, ppo+ws, mc+ws-noexp, mc, ppo]
    tasks: [chair_transport]
    description: "chair-sharp-contact, final weights task 0.5, exploration 0.05, regularisation 0.45"
    set:
      weights.initial: {task: 0.1, exploration: 0.75, regularisation: 0.15}
      weights.final: {task: 0.5, exploration: 0.05, regularisation: 0.45}
      weights.window: [0.125, 0.375]
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
      tasks.chair_transport.contact_sharp_std: 0.1
  chair-sharp-no-failure-bootstrap:
    # chair-sharp-contact with the paper's maths at failures: no multi-critic head bootstraps at a
    # collision or tipover (the cpu profile bootstraps task and regularisation there, so a failure
    # costs the task head failure_penalty and not the rest of its stream: tuning.md, second pass,
    # for boxes at the paper's weights). PPO and PPO+WS always end every stream at a failure, so
    # this is the one way besides the advantage mix in which MC+WS and PPO+WS differ here. PPO and
    # PPO+WS are the same runs as at chair-sharp-contact (another config hash, the same numbers).
    method: [mc+ws, ppo+ws, mc+ws-noexp, mc, ppo]
    tasks: [chair_transport]
    description: "chair-sharp-contact, no multi-critic head bootstrapped at failures (the paper's maths)"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.window: [0.125, 0.375]
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
      profiles.cpu.terminal_bootstrap_groups: []
      tasks.chair_transport.contact_sharp_std: 0.1
  chair-sharp-no-failure-bootstrap-long:
    # chair-sharp-no-failure-bootstrap trained twice as long, the handover still at updates 150..450:
    # its seeds' training success was still rising at update 1200 (seed 0: 5 % at 401-600, 16-20 % at
    # 701-1000, 27-34 % at 1001-1200). 2400 updates is the 60-minute chair budget for one run alone at
    # 2 threads (run 22: 51.5 min); two side by side at 1 thread take about 100 min each.
    method: [mc+ws, ppo+ws, mc+ws-noexp, mc, ppo]
    tasks: [chair_transport]
    description: "chair-sharp-no-failure-bootstrap, 2400 updates (window updates 150..450)"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.window: [0.0625, 0.1875]
      profiles.cpu.updates: 2400
      profiles.cpu.std_range: [0.1, 0.2]
      profiles.cpu.terminal_bootstrap_groups: []
      tasks.chair_transport.contact_sharp_std: 0.1
  chair-sharp-no-failure-bootstrap-slow:
    # chair-sharp-no-failure-bootstrap with the velocity term paying up to 0.3 m/s, not 1 m/s. At its
    # checkpoint 1200 (tuning.md, fifteenth pass, reports/diagnostics/tilt.py) the chair peaks at
    # 1.6 m/s in every outcome and the tipovers come at 2.2 s, the chair still at 1.07 m/s and
    # leaning away from the robot (pushed over): a shove the velocity term pays for. 0.3 m/s is
    # about the mean speed of the pushes that succeed (displacement / completion time: 0.26 m/s).
    method: [mc+ws, ppo+ws, mc+ws-noexp, mc, ppo]
    tasks: [chair_transport]
    description: "chair-sharp-no-failure-bootstrap, velocity term capped at 0.3 m/s"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.window: [0.125, 0.375]
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
      profiles.cpu.terminal_bootstrap_groups: []
      tasks.chair_transport.contact_sharp_std: 0.1
      tasks.chair_transport.object_speed_cap: 0.3
  exploration-first:
    method: mc+ws
    description: "diagnostic, not the paper's method: exploration leads (0.75) and hands over to the task (0.1 -> 0.75) in the window"
    set:
      method.algorithm.group_schedules.task: {kind: linear, from: 0.1, to: 0.75, start: 0.3333333333333333, end: 0.6666666666666666, unit: fraction}
      method.algorithm.group_schedules.exploration: {kind: linear, from: 0.75, to: 0.01, start: 0.3333333333333333, end: 0.6666666666666666, unit: fraction}
  paper-schedule-15k:
    # The paper's weights and window in updates, at CPU size (512 envs, the MLP): task fixed at
    # 0.75, exploration 0.1 -> 0.01 and regularisation 0.15 -> 0.24 over updates 5000..10000 of
    # 15000, as the paper trains. The cpu profile's fixes that are not weights stay (init_std 0.3,
    # actor output gain 0.01, box friction [0.2, 0.6], failure_penalty 1.0, std clamped to
    # [0.1, 0.2]); no multi-critic head bootstrapped at failures (the paper's maths). At 1200 updates
    # (handover at 400..800) these weights kept away from the object; this asks whether the paper's
    # 5000 updates before the handover change that.
    method: [mc+ws, ppo+ws]
    tasks: [box_push]
    description: "the paper's weights and window (updates 5000..10000 of 15000), std clamped to [0.1, 0.2], no failure bootstrap"
    set:
      profiles.cpu.updates: 15000
      profiles.cpu.std_range: [0.1, 0.2]
      profiles.cpu.terminal_bootstrap_groups: []
  paper-penalise:
    # The paper's weights and window (task 0.75; exploration 0.1 -> 0.01 over updates 400..800 of
    # 1200) with the cpu profile's fixes that are not weights (init_std 0.3, actor output gain 0.01,
    # box friction [0.2, 0.6], std clamped to [0.1, 0.2]), the same failure handling for every method
    # (no multi-critic head bootstrapped at failures), and base-object contact penalised instead of
    # ending the episode: a contact that ends the episode costs the task head its per-step position
    # reward for the rest of the episode, the likely cause of the keep-away at the paper's weights.
    # mc is the paper's MC (the initial weights throughout).
    method: [mc+ws, ppo+ws, mc+ws-noexp, mc, ppo]
    tasks: [box_push]
    description: "the paper's weights and window, std clamped to [0.1, 0.2], no failure bootstrap, base contact penalised"
    set:
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
      profiles.cpu.terminal_bootstrap_groups: []
      tasks.box_push.base_contact: penalise
  paper-mc-capped:
    # The paper's MC (its initial weights, task 0.75 / exploration 0.1 / regularisation 0.15, fixed)
    # with the box comparison's other settings (capped-no-failure-bootstrap: std clamped, 1200
    # updates, no head bootstrapped at failures): the MC a symmetric comparison shows beside the
    # exploration-led methods. capped-no-failure-bootstrap's MC (exploration-led weights, fixed) is
    # the named extra.
    method: mc
    tasks: [box_push]
    description: "the paper's MC (fixed at the paper's initial weights), std clamped to [0.1, 0.2], no failure bootstrap, 1200 updates"
    set:
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
      profiles.cpu.terminal_bootstrap_groups: []
  paper-mc-chair:
    # paper-mc-capped on chairs, with the chair comparison's sharp exploration kernel.
    method: mc
    tasks: [chair_transport]
    description: "the paper's MC (fixed at the paper's initial weights) at chair-sharp-no-failure-bootstrap's other settings"
    set:
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
      profiles.cpu.terminal_bootstrap_groups: []
      tasks.chair_transport.contact_sharp_std: 0.1
  # The paper's other questions at the comparisons' settings (the chair sweep's
  # chair-sharp-no-failure-bootstrap, the box comparison's capped-no-failure-bootstrap): each changes
  # one thing against its base, so a difference is that thing's.
  chair-contacts-5:
    method: mc+ws
    tasks: [chair_transport]
    description: "chair-sharp-no-failure-bootstrap with 5 contact candidates per object (paper: too few are over-tracked)"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.window: [0.125, 0.375]
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
      profiles.cpu.terminal_bootstrap_groups: []
      tasks.chair_transport.contact_sharp_std: 0.1
      assets.contacts.count: 5
      assets.out: assets/contacts-5
  chair-contacts-100:
    method: mc+ws
    tasks: [chair_transport]
    description: "chair-sharp-no-failure-bootstrap with 100 contact candidates per object (paper: contact discovery slows on non-convex chairs)"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.window: [0.125, 0.375]
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
      profiles.cpu.terminal_bootstrap_groups: []
      tasks.chair_transport.contact_sharp_std: 0.1
      assets.contacts.count: 100
      assets.out: assets/contacts-100
  chair-candidates-uniform:
    method: mc+ws
    tasks: [chair_transport]
    description: "chair-sharp-no-failure-bootstrap with candidates sampled uniformly on the surface, not by the grasp-candidate algorithm"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.window: [0.125, 0.375]
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
      profiles.cpu.terminal_bootstrap_groups: []
      tasks.chair_transport.contact_sharp_std: 0.1
      assets.contacts.source: uniform
      assets.out: assets/contacts-uniform
  box-window-early:
    method: mc+ws
    tasks: [box_push]
    description: "capped-no-failure-bootstrap with the handover at updates 60..240 of 1200 (the base: 150..450)"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.window: [0.05, 0.2]
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
      profiles.cpu.terminal_bootstrap_groups: []
  box-window-late:
    method: mc+ws
    tasks: [box_push]
    description: "capped-no-failure-bootstrap with the handover at updates 300..600 of 1200 (the base: 150..450)"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.window: [0.25, 0.5]
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
      profiles.cpu.terminal_bootstrap_groups: []
  box-window-step:
    method: mc+ws
    tasks: [box_push]
    description: "capped-no-failure-bootstrap with the weights switched at once at update 300 (a zero-length window)"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.window: [0.25, 0.25]
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
      profiles.cpu.terminal_bootstrap_groups: []
  dishwasher-capped:
    # The dishwasher at the box comparison's settings: exploration-led weights, the std clamped, no
    # multi-critic head bootstrapped at failures. The paper compares MC+WS with PPO here (arm joints
    # near their limits: 59 % fewer steps with MC+WS). The hook-height penalty starts at 0.05 m, not
    # 0.15: a door pulled open leaves the hook 5-10 cm above the floor with the bar inside it, which
    # costs about -1200 to -1900 an episode at 0.15 m against about +110 of task reward
    # (reports/diagnostics/dishwasher_pull.py: a scripted tilted-hook pull opens the door to ~87 deg
    # in 4 of 4 envs at the task's other defaults).
    method: [mc+ws, ppo]
    tasks: [dishwasher_open]
    description: "dishwasher opening at capped-no-failure-bootstrap's settings, hook-height penalty from 0.05 m"
    set:
      weights.initial: {task: 0.1, exploration: 0.75}
      weights.window: [0.125, 0.375]
      profiles.cpu.updates: 1200
      profiles.cpu.std_range: [0.1, 0.2]
      profiles.cpu.terminal_bootstrap_groups: []
      tasks.dishwasher_open.rewards.hook_height.params.min_height: 0.05
