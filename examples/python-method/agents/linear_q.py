"""A linear Q-learner in numpy: the smallest agent an arlpipe pipeline can run as
``kind: python`` (see arlpipe.agent for the protocol).

Q(s, a) = W[a] · s + b[a], learned online by one normalised TD(0) step per transition
(normalised least mean squares, stable for 0 < lr < 2 whatever the observation's size):
    δ = r + γ (1 − terminal) max_a' Q(s', a') − Q(s, a),
    W[a] += lr δ s / (1 + s·s),  b[a] += lr δ / (1 + s·s).
ε-greedy exploration draws from a numpy generator seeded by the stage, and the generator's
state is saved with the weights, so a run is exact: the class claims ``deterministic``.
"""

import json
import os

import numpy as np


class Agent:
    deterministic = True

    def __init__(self, obs_size, n_actions, params, seed):
        self.lr = float(params.get("lr", 0.1))
        self.gamma = float(params.get("gamma", 0.8))
        self.n_actions = n_actions
        self.rng = np.random.default_rng(seed)
        self.w = np.zeros((n_actions, obs_size), dtype=np.float32)
        self.b = np.zeros(n_actions, dtype=np.float32)

    def q(self, obs):
        return self.w @ obs + self.b

    def act(self, obs, epsilon):
        if epsilon > 0 and self.rng.random() < epsilon:
            return int(self.rng.integers(self.n_actions))
        return int(np.argmax(self.q(obs)))

    def observe(self, obs, action, reward, next_obs, terminal):
        boot = 0.0 if terminal else float(np.max(self.q(next_obs)))
        td = reward + self.gamma * boot - float(self.q(obs)[action])
        step = np.float32(self.lr * td / (1.0 + float(obs @ obs)))
        self.w[action] += step * obs
        self.b[action] += step
        return {"loss": td * td, "td_abs": abs(td)}

    def save(self, folder):
        np.save(os.path.join(folder, "w.npy"), self.w)
        np.save(os.path.join(folder, "b.npy"), self.b)
        with open(os.path.join(folder, "rng.json"), "w") as f:
            json.dump(self.rng.bit_generator.state, f, sort_keys=True)

    def load(self, folder):
        self.w = np.load(os.path.join(folder, "w.npy"))
        self.b = np.load(os.path.join(folder, "b.npy"))
        with open(os.path.join(folder, "rng.json")) as f:
            self.rng.bit_generator.state = json.load(f)

    def memory_bytes(self):
        return self.w.nbytes + self.b.nbytes
