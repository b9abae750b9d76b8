"""The cheapest agent the protocol allows: always action 0, learns nothing. What a stage of
it costs beyond the env's steps is the bridge's cost (benches/python_bridge.rs)."""


class Agent:
    deterministic = True

    def __init__(self, obs_size, n_actions, params, seed):
        pass

    def act(self, obs, epsilon):
        return 0

    def observe(self, obs, action, reward, next_obs, terminal):
        return None

    def save(self, folder):
        pass

    def load(self, folder):
        pass
