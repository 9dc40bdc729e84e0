"""
What a sample must satisfy: the rejection reasons and the checks that read its values.

:data:`REJECT_REASONS` names why a sample is refused; the helpers turn a
sample's number sequences and stamp into floats or raise :class:`_Reject`
with one of those reasons.  The sequences the nodes pass (``array('d')``,
tuples of floats) take a fast path without per-item checks.
"""

import array
import math

#: Why a sample was rejected (keys of
#: :meth:`hip_reflex.estimation.estimator.Estimator.rejection_counts`).
REJECT_REASONS = (
    'malformed',        # a field of the wrong type (not numbers / not names)
    'non_finite',       # NaN or inf in a used value or the stamp (or in the result)
    'missing_joint',    # a joint of the model is not in the message
    'duplicate_joint',  # a joint of the model appears more than once
    'length_mismatch',  # position/velocity/effort length differs from names, or
                        # an IMU vector of the wrong length
    'bad_quaternion',   # zero, or |q| off 1 by more than the tolerance
    'out_of_range',     # a finite but implausible value (beyond the configured maxima)
    'stale_stamp',      # older than the last accepted sample of the same stream
    'future_stamp',     # later than ``now`` + tolerance (only when ``now`` is given)
    'wrong_frame',      # an IMU sample whose frame_id is not the configured IMU frame
)


class _Reject(Exception):
    """Internal: a sample is rejected for ``reason``."""

    def __init__(self, reason):
        super().__init__(reason)
        self.reason = reason


def _floats(values, count=None):
    """Return ``values`` as a tuple of floats or raise _Reject."""
    kind = type(values)
    # Fast paths, exact for what the nodes pass (a message's float64[] is an
    # array('d'); conversions build tuples of floats): no per-item checks needed.
    if kind is array.array and values.typecode == 'd':
        out = tuple(values)
    elif kind is tuple and set(map(type, values)) <= _FLOAT_TYPE:
        out = values
    else:
        out = _floats_checked(values)
    if count is not None and len(out) != count:
        raise _Reject('length_mismatch')
    return out


_FLOAT_TYPE = {float}


def _floats_checked(values):
    """Return any sequence of real numbers as a tuple of floats or raise _Reject."""
    if isinstance(values, (str, bytes)):
        raise _Reject('malformed')
    try:
        items = list(values)
        out = tuple(float(v) for v in items)
    except (TypeError, ValueError, OverflowError):
        raise _Reject('malformed') from None
    for v in items:
        if isinstance(v, (str, bytes, bool)):
            raise _Reject('malformed')  # float('1.0') and float(True) would pass
    return out


def _all_finite(values):
    """Return whether every value is finite (the slow check behind a non-finite sum)."""
    return all(map(math.isfinite, values))


def _stamp(value):
    if isinstance(value, bool):
        raise _Reject('malformed')
    try:
        stamp = float(value)
    except (TypeError, ValueError, OverflowError):
        raise _Reject('malformed') from None
    if not math.isfinite(stamp):
        raise _Reject('non_finite')
    return stamp
