"""Every default lives once, in the core: the signature, the stub, the docstring and
the README state what ``rlpf.DEFAULTS`` exports, and an optimiser built with the
defaults spelled out runs exactly as one built with none."""

from __future__ import annotations

import ast
import inspect
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import rlpf

ROOT = Path(__file__).resolve().parents[1]
UNIT2 = [[0.0, 1.0], [-2.0, 3.0]]
#: Defaults that depend on the box: the rule's parameters stand beside them.
DERIVED = {"n_explore_per_dim", "eps0_fraction", "decay_local", "decay_global"}


def options() -> list[inspect.Parameter]:
    return [p for p in inspect.signature(rlpf.RLPF).parameters.values() if p.name != "bounds"]


def test_every_option_has_an_exported_default() -> None:
    names = {p.name for p in options()}
    assert names == set(rlpf.DEFAULTS) - DERIVED
    assert rlpf.DEFAULTS["n_explore_per_dim"] == 10
    assert rlpf.DEFAULTS["eps0_fraction"] == 0.05
    assert rlpf.DEFAULTS["decay_local"] == 1.0 and rlpf.DEFAULTS["decay_global"] == 0.999


def test_the_signature_shows_the_exported_defaults() -> None:
    for p in options():
        assert p.kind is inspect.Parameter.KEYWORD_ONLY, p.name
        assert p.default == rlpf.DEFAULTS[p.name], p.name


def test_the_stub_states_the_exported_defaults() -> None:
    tree = ast.parse((ROOT / "python" / "rlpf" / "_rlpf.pyi").read_text(encoding="utf-8"))
    rlpf_class = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "RLPF")
    init = next(
        n for n in rlpf_class.body if isinstance(n, ast.FunctionDef) and n.name == "__new__"
    )
    stub = {
        arg.arg: ast.literal_eval(default)
        for arg, default in zip(init.args.kwonlyargs, init.args.kw_defaults)
        if default is not None
    }
    assert stub == {p.name: rlpf.DEFAULTS[p.name] for p in options()}


def spelled(name: str, value: Any) -> str:
    return f'{name}="{value}"' if isinstance(value, str) else f"{name}={value!r}"


def test_the_docstring_lists_every_option_with_its_default() -> None:
    doc = rlpf.RLPF.__doc__ or ""
    for p in options():
        assert spelled(p.name, rlpf.DEFAULTS[p.name]) in doc, p.name


def test_the_readme_table_agrees() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    rows = {
        m.group(1): m.group(2) for m in re.finditer(r"^\| `(\w+)`[^|]*\| ([^|]*) \|", readme, re.M)
    }
    d = rlpf.DEFAULTS
    expected = {
        "n_explore": f"{d['n_explore_per_dim']}·d",
        "p_explore": f"{d['p_explore']:g}",
        "eps0": f"{d['eps0_fraction']:.0%}",
        "noise_scale": f'`"{d["noise_scale"]}"`',
        "decay": f"{d['decay_local']:g} with the local scale, {d['decay_global']:g}",
        "sharing": "on" if d["sharing"] else "off",
        "transform": f'`"{d["transform"]}"` with relative β = {d["beta"]:g}',
        "boundary": f'`"{d["boundary"]}"`',
        "search": f'`"{d["search"]}"`',
        "covariance": f'`"{d["covariance"]}"`',
        "sigma0": f"{d['sigma0']:g} of each width",
        "variant": f'`"{d["variant"]}"`',
    }
    assert d["relative_beta"] is True
    for name, text in expected.items():
        assert name in rows, f"README has no row for {name}"
        assert text in rows[name], f"README row {name!r}: {rows[name]!r} lacks {text!r}"


def explicit_defaults() -> dict[str, Any]:
    """The defaults spelled out, except those refused with the others (SIR's under SIS, the
    particle search's noise options under the lineages)."""
    d = rlpf.DEFAULTS
    refused = {"power", "resampling", "ess_threshold", "capacity", "seed"}
    refused |= {"eps0", "decay", "noise", "noise_scale"}
    return {p.name: d[p.name] for p in options() if p.name not in refused}


@pytest.mark.parametrize("seed", [0, 1, 7])
def test_the_spelled_out_defaults_are_the_defaults(seed: int) -> None:
    implicit = rlpf.RLPF(UNIT2, seed=seed)
    explicit = rlpf.RLPF(UNIT2, seed=seed, **explicit_defaults())
    for _ in range(300):
        a, b = implicit.ask(), explicit.ask()
        np.testing.assert_array_equal(a, b)
        r = float(-np.sum((a - 0.4) ** 2))
        implicit.tell(a, r)
        explicit.tell(b, r)
    assert implicit.to_bytes() == explicit.to_bytes()


@pytest.mark.parametrize("seed", [0, 3])
def test_the_spelled_out_particle_defaults_are_its_defaults(seed: int) -> None:
    d = rlpf.DEFAULTS
    noise = {name: d[name] for name in ("eps0", "decay", "noise", "noise_scale")}
    implicit = rlpf.RLPF(UNIT2, seed=seed, search="particles")
    # The lineages' covariance and first step are refused with the particle search.
    lineages_only = {"covariance", "sigma0"}
    spelled_out = {k: v for k, v in explicit_defaults().items() if k not in lineages_only}
    explicit = rlpf.RLPF(UNIT2, seed=seed, **{**spelled_out, **noise, "search": "particles"})
    # The noise options given without a search choose the particle search.
    chosen = rlpf.RLPF(UNIT2, seed=seed, noise=str(d["noise"]))
    for _ in range(300):
        a, b, c = implicit.ask(), explicit.ask(), chosen.ask()
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(a, c)
        r = float(-np.sum((a - 0.4) ** 2))
        for opt in (implicit, explicit, chosen):
            opt.tell(a, r)
    assert implicit.to_bytes() == explicit.to_bytes() == chosen.to_bytes()


def test_sir_defaults_are_the_defaults() -> None:
    d = rlpf.DEFAULTS
    implicit = rlpf.RLPF(UNIT2, seed=3, variant="sir")
    explicit = rlpf.RLPF(
        UNIT2,
        seed=3,
        variant="sir",
        resampling=str(d["resampling"]),
        ess_threshold=float(d["ess_threshold"]),  # type: ignore[arg-type]
    )
    for _ in range(200):
        a = implicit.ask(4)
        np.testing.assert_array_equal(a, explicit.ask(4))
        r = -np.sum((a - 0.4) ** 2, axis=1)
        implicit.tell(a, r)
        explicit.tell(a, r)
    assert implicit.to_bytes() == explicit.to_bytes()


@pytest.mark.parametrize(
    ("options", "named"),
    [
        ({"transform": "power", "beta": 5.0}, "beta"),
        ({"transform": "identity", "relative_beta": False}, "relative_beta"),
        ({"power": 3.0}, "power"),
        ({"transform": "exp", "power": 3.0}, "power"),
        ({"transform": "shift", "power": 3.0}, "power"),
        ({"ess_threshold": 2.0}, "ess_threshold"),
        ({"variant": "sis", "ess_threshold": 0.5}, "ess_threshold"),
        ({"resampling": "residual"}, "resampling"),
    ],
)
def test_an_option_that_does_nothing_is_refused(options: dict[str, Any], named: str) -> None:
    with pytest.raises(ValueError, match=f"{named}=.*does nothing") as info:
        rlpf.RLPF(UNIT2, seed=0, **options)
    value = options[named]
    assert (repr(value) if not isinstance(value, str) else value) in str(info.value)


def test_the_options_given_are_applied() -> None:
    opt = rlpf.RLPF(UNIT2, seed=0, transform="power", power=3.0)
    opt.tell(np.array([0.1, 0.1]), 1.0)
    assert opt.transform == "power"
    opt = rlpf.RLPF(UNIT2, seed=0, p_explore=("linear", 0.1, 50))
    assert opt.p_explore == ("linear", 0.1, 50)
    assert rlpf.RLPF(UNIT2, seed=0).p_explore == rlpf.DEFAULTS["p_explore"]
    assert rlpf.RLPF(UNIT2, seed=0).transform == rlpf.DEFAULTS["transform"]
