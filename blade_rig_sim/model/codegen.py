"""Rendering and the kernel cache.

The physics of :mod:`~blade_rig_sim.model.kernel_source` unrolled for a strip count and an
aerodynamic model (:func:`render`), written once per source version under :func:`cache_dir` and
imported, numba loading its cache or compiling (:func:`compiled`).

The strip loop is unrolled, so that every intermediate lives in a register and a loop over
trajectories has nothing in it but arithmetic. The same rendered rates serve one trajectory
(``_rates`` for RK4: the rig, whole runs; ``_rhs`` with the outputs: scalar outputs, scipy's
integrators, linearisation) and the lanes of a block, whose loop LLVM turns into SIMD code:
one definition, so they all agree bit for bit.

Each rendering comes in two arithmetics
(:data:`~blade_rig_sim.model.arithmetic.ARITHMETIC`): ``exact``, every operation rounded as
written, which every path uses unless told otherwise; and ``fused``, where LLVM may fuse a
multiply and the add that takes its product into one FMA instruction (one rounding instead of
two, so the last bits differ from ``exact``), which the batch offers for sweeps
(:class:`~blade_rig_sim.stepping.batch.BatchStepper`), its accuracy measured in
``benches/bench_arithmetic.py``.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import logging
import os
import re
import sys
import types
from pathlib import Path
from typing import cast

from blade_rig_sim.model import kernel
from blade_rig_sim.model.arithmetic import ARITHMETIC, LANES, Arithmetic
from blade_rig_sim.model.kernel import N_INPUTS, P_FIXED, P_NSTRIP, P_ONERA, FloatArray, Kernel
from blade_rig_sim.model.kernel_source import (
    ENTRIES,
    FUNCTIONS,
    HEADER,
    LINEAR_GAMMA_B,
    ONERA_GAMMA_B,
    ONERA_RATES_PRELUDE,
    OUTPUTS,
    RHS,
    STRIP_LOADS,
    STRIP_OUTPUTS,
    STRIP_RATE_NAMES,
    STRIP_RATES,
    STRIP_SUMS,
)

__all__ = ["cache_dir", "compiled", "compiled_for", "render", "write_once"]


def _strips(template: str, n: int) -> list[str]:
    return [template.format(i=i, k=4 + 6 * i, rbar=P_FIXED + i, delta=P_FIXED + n + i)
            for i in range(n)]


def _join(template: str, count: int, sep: str = ", ") -> str:
    return sep.join(template.format(j=j) for j in range(count))


def _indent(text: str, spaces: int) -> str:
    pad = " " * spaces
    return "\n".join(pad + line if line else line for line in text.splitlines())


def render(n_strips: int, onera: bool, arithmetic: Arithmetic = "exact") -> str:
    """The kernel module's source: ``n_strips`` strips, ONERA or linear aerodynamics.

    In one of the :data:`~blade_rig_sim.model.arithmetic.ARITHMETIC`.

    Parameters
    ----------
    n_strips : int
        The number of strips.
    onera : bool
        ONERA stall aerodynamics (else linear).
    arithmetic : {"exact", "fused"}, optional
        ``exact`` or ``fused``.
    """
    n = n_strips
    ns = 4 + (6 * n if onera else 0)
    gamma_b = ONERA_GAMMA_B if onera else LINEAR_GAMMA_B
    strip_names = [", ".join(f"{name}_{i}" for i in range(n)) for name in ("alpha", "cl", "cm")]
    fields = dict(
        strip_loads="".join(_strips(STRIP_LOADS.replace("{gamma_b}", gamma_b), n)).rstrip(),
        strip_rates=(ONERA_RATES_PRELUDE + "".join(_strips(STRIP_RATES, n))).rstrip()
        if onera else "",
        strip_outputs="".join(_strips(STRIP_OUTPUTS, n)).rstrip(),
        rates=", ".join(_strips(STRIP_RATE_NAMES, n)) if onera else "",
        **{name: op.join(_strips(f"({term})", n)) for name, op, term in STRIP_SUMS},
        alphas=strip_names[0], cls=strip_names[1], cms=strip_names[2])
    rates, outputs = RHS.format(**fields), OUTPUTS.format(**fields)
    functions = FUNCTIONS.format(
        constants=_join("p[{j}]", P_FIXED + 2 * n) + ",",
        state=_join("a[{j} * stride + l]", ns) + ",",
        inputs=_join("a[{j} * stride + l]", N_INPUTS) + ",",
        finite=_join("(abs(x[{j}]) < math.inf)", ns, " & "),
        rates_1=_indent(rates, 4), outputs_1=_indent(outputs, 4), rates_2=_indent(rates, 8),
        store_rates=_indent(_join("dqs[{j} * LANES + l] = rates[{j}]", ns, "\n"), 8))
    entries = ENTRIES.format(
        stage_1=_join("x[{j}] + half * k1[{j}]", ns),
        stage_2=_join("x[{j}] + half * k2[{j}]", ns),
        stage_3=_join("x[{j}] + h * k3[{j}]", ns),
        combine=_join("flush(x[{j}] + sixth * (k1[{j}] + 2.0 * (k2[{j}] + k3[{j}]) + k4[{j}]))",
                      ns))
    body = functions + entries
    words = set(re.findall(r"\b[A-Za-z_]\w*\b", body))
    used = sorted(name for name, value in vars(kernel).items() if name in words
                  and not name.startswith("_") and not isinstance(value, types.ModuleType))
    header = HEADER.format(
        n=n, aero="ONERA" if onera else "linear", ns=ns, np_=P_FIXED + 2 * n, lanes=LANES,
        arithmetic=arithmetic, fastmath=ARITHMETIC[arithmetic],
        kernel_names=", ".join(used),
        aero_import="from blade_rig_sim.model.airfoil import lift_deficit, moment_deficit\n"
        if onera else "")
    return header + body


#: The modules the generated source imports: a change to any of them is a new kernel file (numba
#: checks only a cached function's own file).
_DEPENDENCIES = ("airfoil.py", "arithmetic.py", "elementary.py", "kernel.py", "kernel_source.py",
                 "codegen.py")


def cache_dir() -> Path:
    """Where generated kernels and their numba caches live.

    ``$NUMBA_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/blade_rig_sim``
    (``~/.cache/blade_rig_sim``).
    """
    numba_dir = os.environ.get("NUMBA_CACHE_DIR")
    if numba_dir:
        return Path(numba_dir) / "blade_rig_sim"
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "blade_rig_sim"


@functools.cache
def _force_avx512_width() -> None:
    """The vector width to compile loops at, or None to leave it to LLVM.

    On AVX-512, 8 doubles wide (LLVM's cost model picks 4 there, and 8 measured 1.5× faster).

    ``-force-vector-width`` is a process-wide LLVM option: loops numba compiles later in the
    process get it too (a width choice only; their results are the same).
    """
    import llvmlite.binding as llvm

    if llvm.get_host_cpu_features().get("avx512f", False):
        llvm.set_option("", "-force-vector-width=8")


def write_once(path: Path, text: str) -> None:
    """``text`` into a new file ``path``, whole or not at all, and never over an existing one.

    Numba's cache keys on the source file's mtime, so a process that rewrote the module another had
    just compiled would make its cache stale (seen when two processes started on a cold cache).

    Parameters
    ----------
    path : Path
        The new file.
    text : str
        Its text.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(text)
    try:
        os.link(tmp, path)
    except FileExistsError:
        pass
    finally:
        tmp.unlink()


@functools.cache
def compiled(n_strips: int, onera: bool, arithmetic: Arithmetic = "exact") -> Kernel:
    """The kernel for ``n_strips`` strips and ONERA (else linear) aerodynamics.

    In one of the :data:`~blade_rig_sim.model.arithmetic.ARITHMETIC`. Rendered, written
    under :func:`cache_dir` once per source version, imported (numba then loads its cache or
    compiles).
    """
    _force_avx512_width()
    source = render(n_strips, onera, arithmetic)
    here = Path(__file__).parent
    digest = hashlib.sha256(source.encode())
    for name in _DEPENDENCIES:
        digest.update((here / name).read_bytes())
    aero = "onera" if onera else "linear"
    name = f"rhs_{n_strips}_{aero}_{arithmetic}_{digest.hexdigest()[:16]}"
    path = cache_dir() / f"{name}.py"
    if not path.exists():
        # a warning, so that Python shows it with no logging set up: the wait is otherwise silent
        logging.getLogger(__name__).warning(
            "blade_rig_sim: compiling the kernel for %d strips, %s aerodynamics, %s arithmetic "
            "(once for this version; up to a minute)", n_strips, "ONERA" if onera else "linear",
            arithmetic)
        write_once(path, source)
    # registered before it runs: numba finds a cached function's module in sys.modules
    module_name = f"_blade_rig_sim_{name}"
    spec = importlib.util.spec_from_file_location(module_name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    spec.loader.exec_module(module)
    return cast(Kernel, module)


def compiled_for(p: FloatArray, arithmetic: Arithmetic = "exact") -> Kernel:
    """The kernel of a packed parameter vector.

    In one of the :data:`~blade_rig_sim.model.arithmetic.ARITHMETIC`.

    Parameters
    ----------
    p : numpy.ndarray
        The packed parameter vector (its strip count and aerodynamics choose the kernel).
    arithmetic : {"exact", "fused"}, optional
        ``exact`` or ``fused`` (multiply-adds fused where the hardware has them).
    """
    return compiled(int(p[P_NSTRIP]), bool(p[P_ONERA] > 0.5), arithmetic)
