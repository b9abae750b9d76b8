"""A double DQN with experience replay in PyTorch, as a ``kind: python`` method: the paper's
baseline (section 2.2) written the way most researchers write one, to stand beside
arlpipe's native DDQN in a pipeline (`examples/python-method/torch-dqn.yaml`). An optional
example: it needs `pip install torch`, and CI does not run it.

Parameters (the paper's values as defaults): ``lr`` 1e-3, ``gamma`` 0.8, ``batch`` 32,
``hidden`` [256, 256, 256], ``M`` 5000 (the replay buffer), ``target_sync`` 200 (steps
between copies of the online network into the target network), ``warmup`` 32.

Determinism: the initial weights are drawn under the stage's seed, exploration and the
buffer's samples come from a numpy generator seeded by it and saved with the weights, and
torch runs one thread. Still the same stage twice gave other bytes (measured): `torch.save`
writes a fresh serialization id into every file, and training itself drifted (the same
init's first task ended in other episodes), as CPU kernels may round differently with the
alignment of their operands. So the class does not claim determinism, and arlpipe marks its
stages and reports so.
"""

import json
import os

import numpy as np
import torch


class Agent:
    deterministic = False

    def __init__(self, obs_size, n_actions, params, seed):
        torch.set_num_threads(1)
        self.rng = np.random.default_rng(seed)
        self.n_actions = n_actions
        self.lr = float(params.get("lr", 1e-3))
        self.gamma = float(params.get("gamma", 0.8))
        self.batch = int(params.get("batch", 32))
        self.capacity = int(params.get("M", 5000))
        self.target_sync = int(params.get("target_sync", 200))
        self.warmup = int(params.get("warmup", 32))
        sizes = [obs_size, *params.get("hidden", [256, 256, 256]), n_actions]
        layers = []
        for i, (a, b) in enumerate(zip(sizes, sizes[1:])):
            layers.append(torch.nn.Linear(a, b))
            if i < len(sizes) - 2:
                layers.append(torch.nn.ReLU())
        with torch.random.fork_rng():
            torch.manual_seed(seed % (2**63))
            self.online = torch.nn.Sequential(*layers)
        self.target = torch.nn.Sequential(*[type(l)(l.in_features, l.out_features) if isinstance(l, torch.nn.Linear) else torch.nn.ReLU() for l in layers])
        self.target.load_state_dict(self.online.state_dict())
        self.opt = torch.optim.Adam(self.online.parameters(), lr=self.lr)
        # the buffer: observations as bytes (arlpipe's are multiples of 1/255), a ring of M
        self.obs = np.zeros((self.capacity, obs_size), np.uint8)
        self.next_obs = np.zeros((self.capacity, obs_size), np.uint8)
        self.action = np.zeros(self.capacity, np.int64)
        self.reward = np.zeros(self.capacity, np.float32)
        self.done = np.zeros(self.capacity, np.float32)
        self.seen = 0
        self.steps = 0

    def act(self, obs, epsilon):
        if epsilon > 0 and self.rng.random() < epsilon:
            return int(self.rng.integers(self.n_actions))
        with torch.no_grad():
            return int(self.online(torch.from_numpy(np.array(obs))).argmax())

    def observe(self, obs, action, reward, next_obs, terminal):
        i = self.seen % self.capacity
        self.obs[i] = np.rint(obs * 255)
        self.next_obs[i] = np.rint(next_obs * 255)
        self.action[i], self.reward[i], self.done[i] = action, reward, float(terminal)
        self.seen += 1
        self.steps += 1
        loss = None
        if self.seen >= self.warmup:
            idx = self.rng.integers(min(self.seen, self.capacity), size=self.batch)
            s = torch.from_numpy(self.obs[idx].astype(np.float32) / 255)
            s2 = torch.from_numpy(self.next_obs[idx].astype(np.float32) / 255)
            with torch.no_grad():
                best = self.online(s2).argmax(1, keepdim=True)
                boot = self.target(s2).gather(1, best).squeeze(1)
                y = torch.from_numpy(self.reward[idx]) + self.gamma * (1 - torch.from_numpy(self.done[idx])) * boot
            q = self.online(s).gather(1, torch.from_numpy(self.action[idx]).unsqueeze(1)).squeeze(1)
            loss_t = torch.nn.functional.mse_loss(q, y)
            self.opt.zero_grad()
            loss_t.backward()
            self.opt.step()
            loss = float(loss_t)
        if self.steps % self.target_sync == 0:
            self.target.load_state_dict(self.online.state_dict())
        return None if loss is None else {"loss": loss}

    def on_task_start(self, task):
        pass

    def save(self, folder):
        torch.save({"online": self.online.state_dict(), "target": self.target.state_dict(), "opt": self.opt.state_dict(),
                    "steps": self.steps, "seen": self.seen}, os.path.join(folder, "nets.pt"))
        np.savez(os.path.join(folder, "buffer.npz"), obs=self.obs, next_obs=self.next_obs, action=self.action, reward=self.reward, done=self.done)
        with open(os.path.join(folder, "rng.json"), "w") as f:
            json.dump(self.rng.bit_generator.state, f, sort_keys=True)

    def load(self, folder):
        nets = torch.load(os.path.join(folder, "nets.pt"))
        self.online.load_state_dict(nets["online"])
        self.target.load_state_dict(nets["target"])
        self.opt.load_state_dict(nets["opt"])
        self.steps, self.seen = nets["steps"], nets["seen"]
        b = np.load(os.path.join(folder, "buffer.npz"))
        self.obs, self.next_obs, self.action, self.reward, self.done = b["obs"], b["next_obs"], b["action"], b["reward"], b["done"]
        with open(os.path.join(folder, "rng.json")) as f:
            self.rng.bit_generator.state = json.load(f)

    def memory_bytes(self):
        params = sum(p.numel() * 4 for p in self.online.parameters())
        return 4 * params + self.obs.nbytes + self.next_obs.nbytes
