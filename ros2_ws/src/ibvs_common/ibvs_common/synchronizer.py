"""Pairing messages of several topics by identical header stamps (a small message_filters stand-in)."""
from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Sequence

from ibvs_common.stamps import stamp_key


class ExactTimeSynchronizer:
    """Calls ``callback(*messages)`` once every input has delivered a message with the same stamp.

    Stamps are keyed as ``(sec, nanosec)``. At most ``queue_size`` incomplete stamps are kept; older
    incomplete sets are dropped and counted in ``dropped`` (a frame lost on one topic).
    """

    def __init__(self, inputs: Sequence[str], callback: Callable[..., None], queue_size: int = 10) -> None:
        self._inputs = list(inputs)
        self._callback = callback
        self._queue_size = queue_size
        self._pending: OrderedDict[tuple[int, int], dict[str, object]] = OrderedDict()
        self.dropped = 0

    def add(self, name: str, msg) -> None:
        """Feed the message ``msg`` (with a ``header.stamp``) received on input ``name``."""
        key = stamp_key(msg.header.stamp)
        slot = self._pending.setdefault(key, {})
        slot[name] = msg
        if len(slot) == len(self._inputs):
            del self._pending[key]
            for older in [k for k in self._pending if k < key]:
                del self._pending[older]
                self.dropped += 1
            self._callback(*(slot[i] for i in self._inputs))
            return
        while len(self._pending) > self._queue_size:
            self._pending.popitem(last=False)
            self.dropped += 1
