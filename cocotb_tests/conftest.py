"""Marks ``test_cocotb.py``'s bus cases on the default shape slow (``BUS_CASES``): the
build is a module fixture's parameter, so the pair cannot be marked where it is
parametrised. Runs before ``-m`` deselects (``tryfirst``)."""

import pytest


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items):
    from test_cocotb import BUS_CASES, SLOW_BUS_SHAPE
    for item in items:
        params = getattr(getattr(item, "callspec", None), "params", {})
        built, case = params.get("built"), params.get("testcase")
        if case in BUS_CASES and built is not None and built[0] == SLOW_BUS_SHAPE:
            item.add_marker(pytest.mark.slow)
