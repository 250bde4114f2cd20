"""Shared fixtures: the repository, the `endless` CLI (the reference every test compares with)."""
import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _cli_path():
    env = os.environ.get("ENDLESS_CLI")
    return pathlib.Path(env) if env else ROOT / "build" / "release" / "host" / "endless"


@pytest.fixture(scope="session")
def root():
    return ROOT


@pytest.fixture(scope="session")
def cli():
    """Run the CLI: cli(*args) -> CompletedProcess (text). scripts/test sets ENDLESS_CLI and
    ENDLESS_REQUIRE_CLI=1, so there a missing CLI fails instead of skipping."""
    path = _cli_path()
    if not path.is_file():
        msg = f"the endless CLI is not built at {path} (set ENDLESS_CLI)"
        if os.environ.get("ENDLESS_REQUIRE_CLI") == "1":
            pytest.fail(msg)
        pytest.skip(msg)

    def run(*args, check=True):
        p = subprocess.run([str(path), *map(str, args)], capture_output=True, text=True,
                           cwd=ROOT)
        if check and p.returncode != 0:
            raise AssertionError(f"endless {' '.join(map(str, args))} exited {p.returncode}: "
                                 f"{p.stderr}")
        return p

    return run


@pytest.fixture(scope="session")
def cli_error(cli):
    """cli_error(*args) -> the CLI's one-line message without its 'endless SUBCOMMAND: '
    prefix, asserting exit code 2 (bad input)."""
    def run(*args):
        p = cli(*args, check=False)
        assert p.returncode == 2, (p.returncode, p.stderr)
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1, p.stderr
        prefix = f"endless {args[0]}: "
        assert lines[0].startswith(prefix), lines[0]
        return lines[0][len(prefix):]

    return run


def read_json(path):
    with open(path) as f:
        return json.load(f)
