"""Trains a linear Q-learner (numpy only) through pushing objects' four tasks, unaware of
the task switches, evaluates it greedily on every task after each one and prints the
protocol's P[m][n], P and F. Takes a few seconds:

    python python/examples/continual_sequence.py [steps_per_task]
"""

import sys

import numpy as np

import arlpipe

steps = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
seq = arlpipe.make_sequence("po", tasks=[1, 2, 3, 4], steps_per_task=steps, seed=0, eval_episodes=10)
n_actions = seq.action_space.n
rng = np.random.default_rng(0)


def features(obs):
    # 20×20×3 pooled to 5×5×3, plus a bias: a 76-dimensional linear Q
    return np.append(obs.reshape(5, 4, 5, 4, 3).mean(axis=(1, 3)).ravel(), 1.0)


W = np.zeros((n_actions, 76))
gamma, lr, epsilon = 0.9, 0.05, 0.2


def greedy(obs):
    return int(np.argmax(W @ features(obs)))


obs, info = seq.reset(seed=0)
x = features(obs)
for t in range(steps * len(seq.tasks)):
    a = int(rng.integers(n_actions)) if rng.random() < epsilon else int(np.argmax(W @ x))
    obs, r, terminated, truncated, info = seq.step(a)
    x2 = features(obs)
    target = r + (0.0 if terminated else gamma * np.max(W @ x2))
    W[a] += lr * (target - W[a] @ x) * x
    x = x2
    if terminated or truncated:
        if (t + 1) % steps == 0:  # a task just ended: score every task, fill P's column
            seq.evaluate_all(greedy)
        obs, info = seq.reset()
        x = features(obs)

print("P[m][n] (rows: task evaluated, columns: after training task n)")
for m, row in enumerate(seq.P):
    print(f"  PO{seq.tasks[m]} " + " ".join("   .  " if v is None else f"{v:6.2f}" for v in row))
measures = seq.measures()
print(f"P = {measures['P']:.3f}  F = {measures['F']:.3f}")
