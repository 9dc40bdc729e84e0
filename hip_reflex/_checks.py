"""
Input checks shared by the public entry points (private module).

Each check raises a :class:`ValueError` subclass whose message names the
offending field and value; nothing here uses ``assert``.

"""

import math
import numbers

import numpy as np


def real(name, value, exc, *, positive=False, nonnegative=False):
    """
    Return ``value`` as a finite float or raise ``exc`` naming it.

    Parameters
    ----------
    name : str
        Field name used in the message.
    value : object
        Candidate; ``bool`` and non-real types are rejected.
    exc : type
        Exception class (a ValueError subclass) to raise.
    positive, nonnegative : bool
        Require ``value > 0`` or ``value >= 0``.

    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise exc(f'{name} must be a real number, got {value!r} ({type(value).__name__})')
    out = float(value)
    if not math.isfinite(out):
        raise exc(f'{name} must be finite, got {out!r}')
    if positive and not out > 0.0:
        raise exc(f'{name} must be > 0, got {out!r}')
    if nonnegative and not out >= 0.0:
        raise exc(f'{name} must be >= 0, got {out!r}')
    return out


def optional_positive(name, value, exc):
    """Return ``None`` or a finite positive float, else raise ``exc``."""
    if value is None:
        return None
    return real(name, value, exc, positive=True)


def finite_array(name, value, exc, shape_tail=None):
    """
    Return ``value`` as a finite float64 array, checking its trailing shape.

    Parameters
    ----------
    name : str
        Name used in messages.
    value : array_like
        Candidate array.
    exc : type
        Exception class to raise.
    shape_tail : tuple of int, optional
        Required trailing dimensions, e.g. ``(4,)`` for an ``(N, 4)`` array
        (the array must then have exactly ``len(shape_tail) + 1`` dimensions).

    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise exc(f'{name} must be a numeric array, got {value!r}: {err}') from None
    if shape_tail is not None:
        if arr.ndim != len(shape_tail) + 1 or arr.shape[1:] != tuple(shape_tail):
            raise exc(f'{name} must have shape (N, {", ".join(map(str, shape_tail))}), '
                      f'got shape {arr.shape}')
    bad = ~np.isfinite(arr)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        raise exc(f'{name} must be finite, got {arr[index]!r} at index {index}')
    return arr
