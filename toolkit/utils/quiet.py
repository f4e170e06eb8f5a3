"""Keep library progress output out of `toolkit`'s own: one bar per long step."""

from __future__ import annotations

import importlib
import logging
import types
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from unittest import mock


@contextmanager
def quiet_lerobot() -> Iterator[None]:
    """Silence the bars lerobot prints while saving and merging: `datasets`' per-episode
    "Map" and "Generating train split" bars, the tqdm loops of `aggregate_datasets` and
    `delete_episodes`, and the torchcodec fallback warning (we write no video). Scoped to
    the block; nothing global changes at import.

    `datasets`' global switch is not enough: lerobot's SuppressProgressBars, used inside
    its own functions, switches the bars back on when it exits. So the check itself is
    patched for the duration of the block."""
    hf_tqdm = importlib.import_module("datasets.utils.tqdm")  # `datasets.utils.tqdm` is a class
    aggregate = importlib.import_module("lerobot.datasets.aggregate")
    tools = importlib.import_module("lerobot.datasets.dataset_tools")
    loop = lambda iterable, *args, **kwargs: iterable  # noqa: E731
    codec_log = logging.getLogger("lerobot.utils.import_utils")
    level = codec_log.level
    with ExitStack() as stack:
        stack.enter_context(mock.patch.object(hf_tqdm, "are_progress_bars_disabled", lambda: True))
        stack.enter_context(mock.patch.object(aggregate, "tqdm", types.SimpleNamespace(tqdm=loop)))
        stack.enter_context(mock.patch.object(tools, "tqdm", loop))
        codec_log.setLevel(logging.ERROR)
        stack.callback(codec_log.setLevel, level)
        yield
