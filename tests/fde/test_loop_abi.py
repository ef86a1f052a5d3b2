"""The compiled loop's ABI (issue 22): c/loop.h is the one table of status codes and the data
struct, the ctypes mirror is checked against the library's ``sizeof``, and the driver and the
generated right-hand side compile under the foundation's strict flags with gcc and clang."""

from __future__ import annotations

import ctypes
import re
import subprocess
from shutil import which

import casadi as ca
import numpy as np
import pytest

from fodesign.compiler import STRICT_CFLAGS, compile_library
from fodesign.fde import compiled_build, compiled_loop, solve

C_DIR = compiled_build.DRIVER.parent


def _compiler(cc: str) -> str:
    if which(cc) is None:
        pytest.skip(f"{cc} not installed (apt-get install -y {cc})")
    return cc


@pytest.mark.parametrize("cc", ["gcc", "clang"])
@pytest.mark.parametrize("with_g", [True, False])
def test_driver_compiles_warning_free(tmp_path, cc, with_g):
    # strict flags, -Werror: any warning fails; without a window g the #else branch is built
    defs = ["-DFDE_F=f", "-DFDE_F_WORK=fw"] + (["-DFDE_G=g", "-DFDE_G_WORK=gw"] if with_g else [])
    for src, extra in (("loop.c", defs), ("rows.c", ["-DFDE_H=h", "-DFDE_H_WORK=hw"])):
        out = tmp_path / f"{src}.o"
        cmd = [_compiler(cc), *STRICT_CFLAGS, f"-I{C_DIR}", *extra, "-c", str(C_DIR / src),
               "-o", str(out)]  # fmt: skip
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        assert proc.returncode == 0 and proc.stderr == "", proc.stderr


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_a_generated_loop_builds_with_the_strict_flags(tmp_path, monkeypatch, cc):
    # the whole library (CasADi's C, silenced, and the driver) through load() with each compiler
    monkeypatch.setenv("FODESIGN_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(compiled_build, "_LOADED", {})
    y = ca.MX.sym("y", 3)
    f = ca.Function("f", [ca.MX.sym("t"), y], [-y * ca.sin(y)])
    fns = compiled_build.rhs_functions(f, None, 3, delayed=False)
    loaded = compiled_build.load(fns, cc=_compiler(cc))
    assert loaded.built
    assert {"-Wall", "-Wextra", "-Werror", "-pedantic"} <= set(compiled_build.CFLAGS)


def test_status_codes_are_one_table():
    # Python's table is the header's #defines; every code the driver returns is named there
    header = (C_DIR / "loop.h").read_text()
    assert compiled_loop.STATUS == {"OK": 0, "NONFINITE": 1, "BOUND": 2, "F_FAILED": 3,
                                    "G_FAILED": 4, "NO_MEMORY": 5}  # fmt: skip
    for src in ("loop.c", "rows.c"):
        text = (C_DIR / src).read_text()
        # no bare status numbers: every status assignment or return uses a name
        assert not re.search(r"status = [0-9]", text), src
        used = set(re.findall(r"FDE_STATUS_(\w+)", text))
        assert used and used <= set(compiled_loop.STATUS), (src, used)
    assert "fde_data_size" in header


def test_a_library_whose_struct_differs_is_refused(tmp_path):
    src = tmp_path / "fake.c"
    src.write_text("long long fde_data_size(void) { return 8; }\n")
    lib = ctypes.CDLL(str(compile_library([src], tmp_path / "libfake.so")))
    with pytest.raises(AssertionError, match=r"sizeof\(fde_data\) == \d+"):
        compiled_loop.check_abi(lib)


def test_the_mirror_matches_the_built_driver(tmp_path, monkeypatch):
    monkeypatch.setenv("FODESIGN_CACHE_DIR", str(tmp_path / "cache"))
    y = ca.MX.sym("y", 2)
    f = ca.Function("f", [ca.MX.sym("t"), y], [-y])
    r = solve(f, np.ones(2), np.full(2, 0.7), 0.05, 1e-3, history="soe", engine="c")
    assert r.stats["engine"] == "c"  # load() ran check_abi on this library
    lib = compiled_build.load(compiled_build.rhs_functions(f, None, 2, delayed=False)).lib
    size = lib.fde_data_size
    size.restype = ctypes.c_longlong
    assert size() == ctypes.sizeof(compiled_loop._Data)


def test_native_code_is_keyed_by_the_cpu():
    cmd = compiled_build.find_compiler(None)
    flags = compiled_build.loop_cflags(tuple(cmd))
    key = compiled_build._flags_key(cmd)
    if compiled_build.NATIVE_FLAGS[0] in flags:
        assert compiled_build.cpu_identity() in key  # another CPU: another library
    else:
        assert "cpu" not in key
