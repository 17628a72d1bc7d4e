# Paths for the pytest suite, from ctest's environment (tests/CMakeLists.txt):
# BVHFIT_SHARED_DATASETS (../shared/datasets) and BVHFIT_CLI (build/bin/bvhfit).
import os
import subprocess

import pytest


def _env(name):
    value = os.environ.get(name)
    if not value:
        pytest.fail(f"{name} is not set: run this suite through ctest (ctest -R python)")
    return value


@pytest.fixture(scope="session")
def shared():
    root = _env("BVHFIT_SHARED_DATASETS")
    if not os.path.isdir(root):
        pytest.skip(f"no shared datasets at {root}")
    return lambda relative: os.path.join(root, relative)


@pytest.fixture(scope="session")
def cli():
    exe = _env("BVHFIT_CLI")

    def run(*args):
        return subprocess.run([exe, *args], capture_output=True, text=True)

    return run
