"""A tiny training stage run as its own process, for the kill -9 resume tests:
`python -m tests.agents.resume_child STAGE DATASET OUT [INIT]`."""

import sys

from tests.agents.test_networks import SMALL
from toolkit.agents.bc import BCConfig, pretrain
from toolkit.agents.ddpg import DDPGConfig
from toolkit.agents.online import OnlineConfig, finetune
from toolkit.agents.warmstart import WarmstartConfig, warmstart

STAGES = {
    "pretrain": lambda data, out, init: pretrain(
        data, out, BCConfig(steps=200, batch_size=16, eval_every=20, checkpoint_every=20), SMALL,
        progress=False,
    ),
    "warmstart": lambda data, out, init: warmstart(
        data, init, out, WarmstartConfig(steps=200, eval_every=20, ddpg=DDPGConfig(batch_size=32)),
        progress=False,
    ),
    "finetune": lambda data, out, init: finetune(
        init, data, out,
        OnlineConfig(env_steps=160, eval_every=80, eval_episodes=1, actor_warmup=20,
                     max_episode_steps=40, checkpoint_every=40, ddpg=DDPGConfig(batch_size=32)),
        progress=False,
    ),
}  # fmt: skip

if __name__ == "__main__":
    stage, data, out, *init = sys.argv[1:]
    STAGES[stage](data, out, init[0] if init else None)
