"""
Hypothesis profiles: ``ci`` (derandomised: the same examples on every run) and the default.

``.ci/run`` selects ``ci`` (``HYPOTHESIS_PROFILE=ci``) so that a clean checkout
either passes or fails, never by the luck of the draw; ``make test`` on a
workstation keeps the default random exploration, which is how new failing
examples are found (e.g. the posture solver's fsolve flag, commit ``fe4dd61``).
"""

import os

from hypothesis import settings

settings.register_profile('ci', derandomize=True, print_blob=True)
settings.load_profile(os.environ.get('HYPOTHESIS_PROFILE', 'default'))
