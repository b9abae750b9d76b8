# The authors' runs (aidagroup/adiabatic-rl, commit 56be1e1) where the paper states another
# value: `profile: as-run` in any pipeline turns "as the paper states" into "as its code ran".
# Each line names the file it comes from (docs/fidelity.md has the table of
# the authors' values and their files). Applied last, over the pipeline's own params and bench.
about: the authors' runs where the paper states another value (epsilon 1, gamma 0.1, ratio 3, online babbling, LF and RP order, 30-step episodes, 900-value input, PO and RP terminals, 10 evaluation episodes, truncation as terminal, baselines 128/64 with their learning rates and bootstraps)
methods:
  arl:
    # ε ≡ 1 in all training: after the babbling call on task 0 their ε stays at 1.0
    # (DQNLearner.py:111-115,156; the slip applies to ARL too)
    eps_first: 1.0
    eps_start: 1.0
    eps_end: 1.0
    gamma: 0.1            # iclr25-ar-*.cfg (paper: 0.8)
    gen_ratio: 3          # generated : real 3, iclr25-ar-*.cfg (paper: 2)
    babble_steps: 15000   # x-*.bash:145-184 (paper: 10000)
    babble_ring: 2500     # one SGD step per env step on 64 of a 2500 ring, XLearner.py:81-104
    l_from_babble: false  # L untrained until the first sleep, XLearner.py:81-104
  # The baselines as the authors ran them (po-4-task.bash, colored-lf.bash, colored-cr.bash):
  # hidden 128 and 64 (DQN.py build_dqn_models; paper: 3 x 256), lr 1e-4 on PO and RP
  # (paper: 1e-3; LF's 1e-3 below), and no double DQN: `--dqn_target_network no` on LF and
  # RP, where their target model is the online one (DQNLearner.py:66-75), and `yes` on PO,
  # max of the target network (DQNLearner.py:193-210, 244-248). They had no SFT: ours keeps the
  # paper's rule, the baselines' network at lr / 10.
  ddqn: {eps_first: 1.0, eps_later: 1.0, eps_end: 1.0, hidden: [128, 64], lr: 0.0001, bootstrap: online}   # DQNLearner.py:111-115,156
  dqn: {eps_first: 1.0, eps_later: 1.0, eps_end: 1.0, hidden: [128, 64], lr: 0.0001, bootstrap: online}
  sft: {eps_first: 1.0, eps_later: 1.0, eps_end: 1.0, hidden: [128, 64], lr: 0.00001, bootstrap: online}
methods_on:
  lf:   # colored-lf.bash: --dqn_adam_lr 1e-3
    ddqn: {lr: 0.001}
    dqn: {lr: 0.001}
    sft: {lr: 0.0001}
  po:   # po-4-task.bash: --dqn_target_network yes (update every 200 steps, ours too)
    ddqn: {bootstrap: target}
    dqn: {bootstrap: target}
    sft: {bootstrap: target}
defaults:
  # 10 greedy episodes per evaluation (x-lf.bash, x-po.bash, x-cr.bash `--evaluation_duration
  # 10`; paper: 25), and a step cap stored as terminal for every learner (RLAgent.py:206
  # stores `terminated or truncated`)
  eval_episodes: 10
  truncation: terminal
bench:
  lf:
    # task order red, blue, green, yellow (x-lf.bash, colored-lf.bash); the paper: red, green, blue, yellow
    ground_colors: [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.5, 0.0], [1.0, 1.0, 0.0]]
    max_episode_steps: 30   # training episodes capped at 30 steps, x-lf.bash:140 (paper: 25000)
    # the input: rows 1-2 of the 4-row image, every 2nd column, 3 frames = 6 x 50 x 3 = 900
    # (LineFollowing.py:30,72,99; paper: the middle 4 rows of 100, 12 x 100 x 3 = 3600)
    obs_rows: 2
    obs_column_stride: 2
  po:
    lost_sight_reward: 0.0  # PushingObjects.py:129-132 (paper: -1)
    min_object_pixels: 5    # lost sight below 5 object pixels, PushingObjects.py:127 (paper: none seen)
    # the camera: 60 degrees (models/po_models/3pi_front_cam_robot/model.sdf:684; paper: 50),
    # 80 x 80 kept every 4th pixel, i.e. point samples (PushingObjects.py:81,102): one ray per
    # pixel of the 20 x 20 (their samples sit 1.5 of 80 pixels left and up of ours)
    fov_deg: 60.0
    supersample: 1
  rp:
    # leaving and losing sight -10, catch = centres within ±0.21 m, terminal rewards replace A
    # (CatchingRobot.py:153-193; paper: leaving -1, runner lost -1)
    leave_reward: -10.0
    lost_sight_reward: -10.0
    catch_box: 0.21
    terminal_replaces_a: true
    # the camera as PO's: 60 degrees, point samples (models/cr_models/catcher_robot/model.sdf:676-700,
    # CatchingRobot.py:112,135; paper: 50)
    fov_deg: 60.0
    supersample: 1
    # runner order red cube, blue sphere, green capsule, yellow cylinder (x-cr.bash:145; the
    # paper and colored-cr.bash: red, green, blue, yellow)
    runner_colors: [[1.0, 0.1, 0.1], [0.1, 0.1, 1.0], [0.1, 1.0, 0.1], [1.0, 1.0, 0.1]]
    runner_shapes: [{cube: {size: 0.2}}, {sphere: {radius: 0.1}}, {capsule: {radius: 0.1, half_height: 0.1}}, {cylinder: {radius: 0.1, half_height: 0.1}}]
    # episodes end after 30 actions with the timeout's -10, in training and evaluation
    # (x-cr.bash:143 `--max_steps_per_episode 30`, CatchingRobot.py:183-186; paper: 80). A
    # 30-step episode earns at most about 29 + 10: the paper's RP returns of 50 and more
    # cannot come from this script as it stands.
    timeout_steps: 30
