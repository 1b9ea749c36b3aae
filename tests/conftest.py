"""Test-wide settings.

Hypothesis draws the same examples on every run (``derandomize``), so that a test run is
reproducible, as every simulation here is, and CI cannot fail on a draw no one can repeat.
``HYPOTHESIS_PROFILE=explore pytest`` draws fresh examples to look for new failures; a
failure found that way becomes a test of its own (``tests/test_dcsdm.py`` has one).
"""

import os

from hypothesis import settings

settings.register_profile("repeatable", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))
