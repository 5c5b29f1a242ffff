"""Smoke test of an installed rlpf wheel, run by .ci/run in a fresh venv without Rust.

Usage: python wheel_smoke.py README.md   (from outside the checkout)
"""

from __future__ import annotations

import contextlib
import io
import pickle
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

import numpy as np

import rlpf


def main(readme: Path) -> None:
    assert shutil.which("cargo") is None and shutil.which("rustc") is None, "Rust is on the PATH"
    site = Path(sysconfig.get_paths()["purelib"]).resolve()
    here = Path(rlpf.__file__).resolve()
    assert site in here.parents, f"rlpf comes from {here}, not from the venv's {site}"
    compiled = Path(rlpf._rlpf.__file__).name
    assert ".abi3." in compiled, f"the extension is not abi3: {compiled}"

    opt = rlpf.RLPF([(-1.0, 1.0), (0.0, 2.0)], seed=3)
    assert opt.best is None
    thetas = opt.ask(64)
    opt.tell(thetas, -np.sum(thetas**2, axis=1))
    twin = pickle.loads(pickle.dumps(opt))
    assert np.array_equal(twin.ask(8), opt.ask(8)), "a restored optimiser must continue exactly"
    with tempfile.TemporaryDirectory() as tmp:
        opt.save(Path(tmp) / "run.rlpf")
        assert rlpf.RLPF.load(Path(tmp) / "run.rlpf").told == 64

    # The README's first example, as printed there.
    first = re.findall(r"```python\n(.*?)```", readme.read_text(encoding="utf-8"), re.S)[0]
    namespace: dict[str, object] = {}
    with contextlib.redirect_stdout(io.StringIO()):
        exec(compile(first, str(readme), "exec"), namespace)
    theta, reward = namespace["opt"].best  # type: ignore[attr-defined]
    assert reward > 999.0 and abs(abs(theta[0]) - 25.0) < 1.0, (theta, reward)

    version = subprocess.run(["rlpf", "--version"], capture_output=True, text=True, check=True)
    assert version.stdout.strip() == f"rlpf {rlpf.__version__}", version.stdout
    print(f"wheel ok: rlpf {rlpf.__version__} ({compiled}) on Python {sys.version.split()[0]}")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
