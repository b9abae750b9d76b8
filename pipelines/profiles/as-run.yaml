# The authors' runs (aidagroup/adiabatic-rl, commit 56be1e1) where the paper states another
# value: `profile: as-run` in any pipeline turns "as the paper states" into "as its code ran".
# Each line names the file it comes from (docs/fidelity.md has the table of
# the authors' values and their files). Applied last, over the pipeline's own params and bench.
about: the authors' runs where the paper states another value (epsilon 1, gamma 0.1, ratio 3, online babbling, LF order, 30-step episodes and 900-value input, PO and RP terminals)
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
  ddqn: {eps_first: 1.0, eps_later: 1.0, eps_end: 1.0}   # DQNLearner.py:111-115,156
  dqn: {eps_first: 1.0, eps_later: 1.0, eps_end: 1.0}
  sft: {eps_first: 1.0, eps_later: 1.0, eps_end: 1.0}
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
  rp:
    # leaving and losing sight -10, catch = centres within ±0.21 m, terminal rewards replace A
    # (CatchingRobot.py:153-193; paper: leaving -1, runner lost -1)
    leave_reward: -10.0
    lost_sight_reward: -10.0
    catch_box: 0.21
    terminal_replaces_a: true
