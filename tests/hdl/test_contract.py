"""The decoder's contract stands alone: importing it loads no Amaranth and nothing of the
project above it (the static rule is import-linter's, in pyproject.toml)."""

import subprocess
import sys


def loaded_by(statement):
    code = (f"{statement}; import sys; "
            "print(' '.join(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('amaranth', 'cocotb', 'firmware', 'sim', 'hdl'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    return set(out)


def test_importing_the_contract_loads_no_amaranth():
    mods = loaded_by("import hdl.contract, hdl.contract.model, hdl.contract.regmap, "
                     "hdl.contract.params, hdl.contract.float_model, hdl.contract.options")
    assert mods, "the contract itself was not loaded"
    assert {m.split(".")[0] for m in mods} == {"hdl"}
    assert all(m == "hdl" or m.startswith("hdl.contract") for m in mods), sorted(mods)


def test_the_rtl_does_load_amaranth():
    # The check above can fail: importing an RTL block shows up in sys.modules.
    mods = loaded_by("import hdl.rtl.decoder")
    assert "amaranth" in mods and "hdl.rtl.decoder" in mods
