"""Session fixtures: one cache directory and one embedded package per test session."""

from __future__ import annotations

import shutil

import pytest

import fodesign
from codegen.build import find_compiler
from codegen.compiled import compile_controllers
from codegen.embedded import write_embedded
from codegen.errors import CompilerNotFoundError
from tests.codegen.support import make


@pytest.fixture(scope="session")
def paper():
    return fodesign.load_scenario("paper")


@pytest.fixture(scope="session")
def c_compiler():
    """The C compiler (``$CC`` or ``cc``); CI installs it (build-essential)."""
    try:
        return find_compiler()
    except CompilerNotFoundError as exc:
        pytest.skip(f"no C compiler: {exc} (apt-get install -y build-essential)")


@pytest.fixture(scope="session")
def cache_dir(tmp_path_factory, c_compiler):
    """Compiled artefacts of this session (never the user's .fodesign-cache)."""
    return tmp_path_factory.mktemp("fodesign-cache")


@pytest.fixture(scope="session")
def compiled(paper, cache_dir):
    return compile_controllers(paper, cache_dir=cache_dir)


@pytest.fixture(scope="session")
def package(paper, tmp_path_factory, c_compiler):
    """The paper's embedded package, built with the default compiler (``make``)."""
    if shutil.which("make") is None:
        pytest.skip("make not installed (apt-get install -y build-essential)")
    out = tmp_path_factory.mktemp("embedded")
    pkg = write_embedded(paper, out, example_steps=300, bench_repeats=5000)
    build = make(out, "all")
    assert build.returncode == 0, build.stdout + build.stderr
    return pkg, build
