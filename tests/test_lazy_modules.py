"""``import rlpf`` is light; its submodules load on first use and name their extra when missing."""

from __future__ import annotations

import subprocess
import sys

import pytest

import rlpf

HEAVY = ("gymnasium", "ray", "matplotlib", "optuna", "distributed")


def _run(code: str) -> str:
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_import_rlpf_loads_no_optional_dependency() -> None:
    out = _run(f"import sys, rlpf; print([m for m in {HEAVY!r} if m in sys.modules])")
    assert out == "[]"


def test_submodules_after_a_plain_import() -> None:
    out = _run(
        "import sys, rlpf\n"
        "print(callable(rlpf.online.run), callable(rlpf.space.Float), "
        "callable(rlpf.rl.policy_search), 'gymnasium' in sys.modules)\n"
        "rlpf.rl.EpisodeReturn('CartPole-v1')\n"
        "print('gymnasium' in sys.modules)"
    )
    # rlpf.rl itself imports gymnasium only when an environment is made
    assert out.splitlines() == ["True True True False", "True"]


@pytest.mark.parametrize(
    ("blocked", "code", "extra"),
    [
        ("gymnasium", "rlpf.rl.EpisodeReturn('CartPole-v1')", "rl"),
        ("ray", "rlpf.ray", "ray"),
        ("optuna", "rlpf.optuna", "optuna"),
        ("matplotlib", "rlpf.plot", "plot"),
    ],
)
def test_a_missing_dependency_names_its_extra(blocked: str, code: str, extra: str) -> None:
    # sys.modules[name] = None makes `import name` fail, as if it were not installed
    out = _run(
        f"import sys; sys.modules[{blocked!r}] = None\n"
        "import rlpf\n"
        f"try:\n    {code}\nexcept ImportError as exc:\n    print(exc)"
    )
    assert f"pip install 'rlpf[{extra}]'" in out


def test_unknown_attribute() -> None:
    with pytest.raises(AttributeError, match="no_such_thing"):
        rlpf.no_such_thing  # noqa: B018
    assert {"online", "rl", "ray", "space", "plot", "optuna"} <= set(dir(rlpf))
