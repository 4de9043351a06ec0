"""The vectorised kernel: its elementary functions against libm, and the batched stepper (lanes,
compaction of diverged rows) against the single-trajectory stepper, bit for bit."""

from __future__ import annotations

import math
from pathlib import Path

import numba
import numpy as np
import pytest

from blade_rig_sim.errors import InputError
from blade_rig_sim.model import codegen, elementary
from blade_rig_sim.model.presets import preset
from blade_rig_sim.stepping.batch import BatchStepper
from blade_rig_sim.stepping.stepper import Stepper


@numba.njit(cache=True)
def _apply(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    out = np.empty((5, x.size))
    for i in range(x.size):
        out[0, i] = elementary.atan(x[i])
        out[1, i] = elementary.atan2(y[i], x[i])
        out[2, i], out[3, i] = elementary.sincos(x[i])
        out[4, i] = elementary.exp_small(min(max(x[i], -2.0), 2.0))
    return out


def _ulps(got: np.ndarray, want: np.ndarray, scale: np.ndarray | None = None) -> float:
    ref = np.abs(want) if scale is None else scale
    return float(np.max(np.abs(got - want) / np.spacing(ref)))


def test_elementary_functions_are_within_their_documented_ulps_of_libm() -> None:
    rng = np.random.default_rng(7)
    x = np.concatenate([rng.uniform(-3.0, 3.0, 200_000),
                        rng.choice([-1.0, 1.0], 200_000) * 10 ** rng.uniform(-8, 5, 200_000)])
    y = rng.normal(size=x.size) * 10 ** rng.uniform(-3, 3, x.size)
    got = _apply(x, y)
    assert _ulps(got[0], np.arctan(x)) <= 2
    assert _ulps(got[1], np.arctan2(y, x)) <= 2
    scale = np.maximum(np.abs(x), 1.0)
    assert _ulps(got[2], np.sin(x), scale) <= 2
    assert _ulps(got[3], np.cos(x), scale) <= 2
    e = np.clip(x, -2.0, 2.0)
    assert _ulps(got[4], np.exp(e)) <= 5
    assert elementary.atan2(0.0, -1.0) == pytest.approx(math.pi)
    assert elementary.atan2(-1e-300, -1.0) == pytest.approx(-math.pi)


def _rows(
    case: str, m: int, duration_s: float, **inputs: np.ndarray
) -> tuple[BatchStepper, list[Stepper]]:
    """A batch of m rows and the m single steppers of the same initial states and inputs,
    both advanced ``duration_s``."""
    cfg = preset(case)
    batch = BatchStepper(cfg, m)
    phi = np.linspace(-0.3, 0.3, m)
    batch.reinit(phi=phi, beta_dot=np.linspace(0.5, -0.5, m))
    batch.set_inputs(**inputs)
    singles = []
    for i in range(m):
        s = Stepper(cfg)
        state = s.current_state().copy()
        state[0], state[3] = batch.current_state()[i, 0], phi[i]
        s.set_state(state)
        s.set_inputs(**{name: float(v[i]) for name, v in inputs.items()})
        singles.append(s)
    nsteps = round(duration_s / cfg.dt_s)
    buf = batch.sample_buffer(["phi", "beta_dot"], nsteps)
    batch.advance(nsteps, record=buf)
    traj = [s.record(nsteps) for s in singles]
    for i, t in enumerate(traj):
        n = int(buf.count[i])
        assert np.array_equal(buf.x[i, :n, 0], t.states[:n, 3])
        assert np.array_equal(buf.dx[i, :n, 1], t.derivs[:n, 0])
    return batch, singles


@pytest.mark.parametrize("case", ["A", "C"])
def test_batched_rows_equal_single_trajectories_bit_for_bit(case: str) -> None:
    m = codegen.LANES + 5  # a full block and a partial one
    rng = np.random.default_rng(3)
    airspeed = rng.uniform(9.0, 14.0, m)
    theta_s = np.radians(rng.uniform(0.0, 3.0, m))
    omega = rng.uniform(0.0, 20.0, m)
    batch, singles = _rows(case, m, 2.0, airspeed_mps=airspeed, theta_s_rad=theta_s,
                           omega_radps=omega)
    for i, s in enumerate(singles):
        assert np.array_equal(batch.current_state()[i], s.current_state())


def test_diverged_rows_are_compacted_away_and_the_rest_are_unchanged() -> None:
    # case B far above its flutter boundary from large pitch: many rows diverge, at different
    # steps, while the others go on in the lanes they are moved to
    m = codegen.LANES + 9
    airspeed = np.where(np.arange(m) % 3 == 0, 30.0, 15.0)
    batch, singles = _rows("B", m, 3.0, airspeed_mps=airspeed)
    died = batch.div_step >= 0
    assert 0 < died.sum() < m
    for i, s in enumerate(singles):
        assert np.array_equal(batch.current_state()[i], s.current_state())
        if died[i]:
            assert s.diverged_at == batch.div_step[i]
        else:
            assert s.diverged_at is None


def test_fused_arithmetic_agrees_with_exact_as_a_rounding_does_and_is_refused_if_unknown() -> None:
    # case C settled on its forced LCO (periodic-11) after 10 s: the two arithmetics part in
    # the last digits only (in the transient, near 2 s, by up to 3e-9 of a state's scale),
    # and the fused one really is another compilation (not bit-identical)
    cfg = preset("C")
    runs = {}
    for arithmetic in ("exact", "fused"):
        batch = BatchStepper(cfg, 4, arithmetic=arithmetic)
        batch.reinit(phi=np.linspace(-0.2, 0.2, 4))
        batch.advance(10_000)
        runs[arithmetic] = batch.current_state()
    scale = np.abs(runs["exact"]).max(axis=0)
    assert np.all(np.abs(runs["fused"] - runs["exact"]) <= 1e-10 * scale)
    assert not np.array_equal(runs["fused"], runs["exact"])
    assert BatchStepper(cfg, 1, arithmetic="fused").select([0]).arithmetic == "fused"
    assert "FASTMATH = {\"contract\"}" in codegen.render(4, True, "fused")
    assert "FASTMATH = False" in codegen.render(4, True)
    with pytest.raises(InputError, match="arithmetic must be one of exact, fused, got 'fast'"):
        BatchStepper(cfg, 1, arithmetic="fast")  # type: ignore[arg-type]


def test_the_one_rhs_serves_every_entry_point() -> None:
    source = codegen.render(4, True)
    # the rendered rates appear in the single trajectory's _rates (RK4) and _rhs (with the
    # outputs) and in the lane loop, the outputs only in _rhs, nowhere else; every entry point
    # of the Kernel protocol is defined once
    assert source.count("dcmb_d_3 = stall_rate(") == 3
    assert source.count("cl_tot = 0.0 + ") == 1
    for name in ("eval_rhs", "outputs", "rk4_step", "check_state", "advance", "run",
                 "advance_batch"):
        assert source.count(f"\ndef {name}(") == 1
    assert codegen.compiled(4, True) is codegen.compiled(4, True)


def test_a_generated_module_is_written_once_and_never_rewritten(tmp_path: Path) -> None:
    # a second process that found no module, rendered it and writes it after the first one
    # must leave the first one's file (its mtime is the key of numba's cache) as it is
    path = tmp_path / "kernels" / "rhs.py"
    codegen.write_once(path, "first")
    before = path.stat()
    codegen.write_once(path, "second")
    after = path.stat()
    assert path.read_text() == "first"
    assert (after.st_mtime_ns, after.st_ino) == (before.st_mtime_ns, before.st_ino)
    assert [p.name for p in path.parent.iterdir()] == ["rhs.py"]


VARIANTS = [(n, onera) for n in range(1, 9) for onera in (True, False)]


@pytest.mark.parametrize(("n_strips", "onera"), VARIANTS)
def test_every_kernel_variant_renders_to_valid_python(n_strips: int, onera: bool) -> None:
    source = codegen.render(n_strips, onera)
    compile(source, f"rhs_{n_strips}_{onera}.py", "exec")  # a SyntaxError fails here
    assert "import *" not in source and "noqa" not in source


@pytest.mark.integration  # ruff is a process of its own
def test_every_kernel_variant_lints_clean(tmp_path: Path) -> None:
    """The physics lives in templates that ruff cannot read as written; the rendered modules
    it can: no undefined or unused name in any variant (pyflakes' rules)."""
    import subprocess
    import sys

    files = []
    for n, onera in VARIANTS:
        path = tmp_path / f"rhs_{n}_{'onera' if onera else 'linear'}.py"
        path.write_text(codegen.render(n, onera))
        files.append(str(path))
    ruff = Path(sys.executable).with_name("ruff")
    done = subprocess.run([str(ruff), "check", "--isolated", "--select", "F,E9", *files],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stdout[-3000:]
