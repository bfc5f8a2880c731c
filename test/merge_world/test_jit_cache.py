"""A cached numba kernel that calls a jitted function of another module is recompiled when that module changes
(merge_world.jit_cache.drop_stale); without it numba runs the old code from its cache."""
import subprocess
import sys
import textwrap

import pytest

USER = """
from numba import njit
import dep
{drop}

@njit(cache=True)
def kernel():
    return dep.value()

{call}
print(kernel())
"""


def run(tmp_path, dep_value: int, drop: bool) -> str:
    (tmp_path / "dep.py").write_text(f"from numba import njit\n\n@njit\ndef value():\n    return {dep_value}\n")
    call = "drop_stale([kernel], dep)" if drop else ""
    imp = "from merge_world.jit_cache import drop_stale" if drop else ""
    user = tmp_path / "user.py"
    if not user.exists():   # written once: numba keys its cache on this file, which does not change
        user.write_text(textwrap.dedent(USER.format(drop=imp, call=call)))
    out = subprocess.run([sys.executable, "user.py"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


@pytest.mark.parametrize("drop", [False, True])
def test_a_change_in_a_called_module_reaches_a_cached_kernel_only_with_drop_stale(tmp_path, drop):
    assert run(tmp_path, 1, drop) == "1"
    got = run(tmp_path, 2, drop)
    assert got == ("2" if drop else "1"), got   # without drop_stale: numba's documented stale cache
