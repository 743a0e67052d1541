"""Print the bad-input tally (tests/bad_input_tally.py) at the end of a pytest session."""

from __future__ import annotations

import sys


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    mod = sys.modules.get("evride_bad_input_tally")
    tally = getattr(mod, "SESSION", None)
    if tally is not None and tally.results:
        terminalreporter.section("bad-input tally")
        for line in tally.summary().splitlines():
            terminalreporter.write_line(line)
        for r in tally.failures:
            terminalreporter.write_line(r.line())
