"""Helper of the bad-input corpus (tests/test_bad_inputs_*.py)."""

from __future__ import annotations

import re

import pytest

from cdpr_pin.exceptions import CdprError


def expect(call, exc, *patterns) -> str:
    """Run ``call``; it must raise ``exc`` (a CdprError subclass; any other exception fails
    the test) whose message matches every regular expression of ``patterns``."""
    assert issubclass(exc, CdprError)
    with pytest.raises(exc) as info:
        call()
    message = str(info.value)
    for pattern in patterns:
        assert re.search(pattern, message), f"{pattern!r} not in {message!r}"
    return message
