"""The paper's CNN-GRU actor and critic, BC pretraining, checkpoints and the policy API."""


def load_policy(run):
    """A trained policy from a run directory: `reset()` and `act(obs) -> action`."""
    from toolkit.agents.policy import load_policy as _load

    return _load(run)
