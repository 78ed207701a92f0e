"""Input checks shared by every numerical core of the product.

Bad numbers must never turn into a silent NaN joint command: every core function validates its inputs
with these helpers and raises an :class:`~ibvs_core.errors.IbvsInputError` (or a subclass) that names the bad item.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ibvs_core.errors import IbvsInputError


def as_finite_array(name: str, value: object, shape: Sequence[int | None] | None = None,
                    error: type[IbvsInputError] = IbvsInputError) -> np.ndarray:
    """Return ``value`` as a float ndarray, raising ``error`` if it is not finite or not of ``shape``.

    ``shape`` may contain ``None`` for a free dimension, e.g. ``(None, 2)`` for N pixel points.
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise error(f"{name}: not a numeric array ({exc})") from exc
    if shape is not None:
        if array.ndim != len(shape) or any(
                want is not None and have != want for have, want in zip(array.shape, shape)):
            wanted = "x".join("N" if s is None else str(s) for s in shape)
            raise error(f"{name}: expected shape {wanted}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise error(f"{name}: contains NaN or inf")
    return array
