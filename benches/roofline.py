"""A roofline of the batch kernel on this machine: how near its limit the kernel runs.

Three numbers, each measured or counted here, none assumed:

* **Work per RK4 step**, counted from the rendered source (``codegen.render``): every ``+ − ×``
  and ``÷`` of ``rk4_step``, the helper functions (``elementary``'s atan2 / exp / sincos,
  ``airfoil``'s deficits, the freeplay moment) counted where they are called. Both sides of a
  branch are counted, as the vectorised lane loop computes both and selects. Loop-invariant
  products of parameters are counted too, so this is an upper bound on what the lanes execute.
* **Peak** of this machine: a register-resident AVX2 FMA probe (12 independent ymm chains
  written in LLVM IR, no memory traffic), on every core, against cores × FMA pipes × lanes ×
  2 × clock, the clock measured by a chain of dependent integer adds (one cycle each, opaque
  to the optimiser) rather than read from ``/proc/cpuinfo``. ``../shared/tools/peak_avx2.c``
  (the same loops in C intrinsics) is the independent check: the two agree within a few %.
* **Where the kernel is**: the batch stepper's trajectory-steps/s × FLOPs per step, in each
  arithmetic (``exact``, and ``fused`` with its FMAs, the same work counted); and the
  divisions against the divider's own peak (a second probe), since a division is not an FMA.

    python benches/roofline.py [--case C] [--batch 4096] [--seconds 2]
"""

from __future__ import annotations

import argparse
import ast
import importlib
import inspect
import json
import os
import time
from collections import Counter

import numpy as np

from blade_rig_sim.model import codegen
from blade_rig_sim.model.arithmetic import ARITHMETIC

#: Names the counter follows into their own source (the kernel's helpers).
MODULES = ("blade_rig_sim.model.elementary", "blade_rig_sim.model.airfoil",
           "blade_rig_sim.model.freeplay", "blade_rig_sim.model.kernel")


class Work(ast.NodeVisitor):
    """FLOPs of a function's body, following calls into the functions it can see."""

    def __init__(self, functions: dict[str, ast.FunctionDef], memo: dict[str, Counter[str]]):
        self.functions, self.memo = functions, memo
        self.count: Counter[str] = Counter()

    def visit_BinOp(self, node: ast.BinOp) -> None:
        if isinstance(node.op, (ast.Add, ast.Sub, ast.Mult)):
            self.count["add/mul"] += 1
        elif isinstance(node.op, ast.Div):
            self.count["div"] += 1
        elif isinstance(node.op, ast.Pow):
            self.count["pow"] += 1
        self.generic_visit(node)

    def visit_Compare(self, node: ast.Compare) -> None:
        self.count["compare"] += len(node.ops)
        self.generic_visit(node)

    def visit_Call(self, node: ast.Call) -> None:
        name = node.func.id if isinstance(node.func, ast.Name) else getattr(
            node.func, "attr", "")
        if name in self.functions:
            self.count.update(cost(name, self.functions, self.memo))
        elif name in ("sqrt", "floor", "abs", "min", "max"):
            self.count[name] += 1
        elif name not in ("range", "_state", "float", "int", "len"):
            self.count[f"call {name}"] += 1
        self.generic_visit(node)


def cost(name: str, functions: dict[str, ast.FunctionDef],
         memo: dict[str, Counter[str]]) -> Counter[str]:
    """The work of one call of ``name`` (memoised)."""
    if name not in memo:
        work = Work(functions, memo)
        for stmt in functions[name].body:
            work.visit(stmt)
        memo[name] = work.count
    return memo[name]


def functions_of(source: str) -> dict[str, ast.FunctionDef]:
    """Every function the rendered kernel and its helper modules define, by name."""
    found: dict[str, ast.FunctionDef] = {}
    for module in MODULES:
        tree = ast.parse(inspect.getsource(importlib.import_module(module)))
        found.update({f.name: f for f in tree.body if isinstance(f, ast.FunctionDef)})
    found.update({f.name: f for f in ast.parse(source).body if isinstance(f, ast.FunctionDef)})
    return found


def step_work(onera: bool, n_strips: int = 4) -> Counter[str]:
    """The counted work of one trajectory's RK4 step."""
    return cost("rk4_step", functions_of(codegen.render(n_strips, onera)), {})


#: Independent accumulators of the probes: more than FMA latency × pipes (4 × 2 on Zen 3).
CHAINS = 12
_LANES = 4  # AVX2: four doubles to a ymm register


def _probe_ir(op: str) -> str:
    """LLVM IR of a loop of CHAINS independent <4 x double> operations in registers.

    ``fma``, ``div``, or ``mul/add`` (multiplies and adds alternating, unfused, as the kernel
    has them: numba asks LLVM for no contraction without fastmath).
    """
    vec = f"<{_LANES} x double>"

    def splat(name: str, scalar: str) -> str:
        return (f"  %{name}v = insertelement {vec} undef, double %{scalar}, i32 0\n"
                f"  %{name} = shufflevector {vec} %{name}v, {vec} undef, "
                f"<{_LANES} x i32> zeroinitializer")

    lines = [f"declare {vec} @llvm.fma.v4f64({vec}, {vec}, {vec})",
             "define double @probe(i64 %reps, double %x0, double %m0, double %c0) {",
             "entry:", splat("x", "x0"), splat("m", "m0"), splat("c", "c0")]
    lines += [f"  %init{i} = fadd {vec} %x, <" + ", ".join(
        f"double {i}.{k}" for k in range(_LANES)) + ">" for i in range(CHAINS)]
    lines += ["  br label %loop", "loop:", "  %i = phi i64 [ 0, %entry ], [ %i1, %loop ]"]
    lines += [f"  %a{i} = phi {vec} [ %init{i}, %entry ], [ %n{i}, %loop ]"
              for i in range(CHAINS)]
    body = {"fma": f"call {vec} @llvm.fma.v4f64({vec} %a{{i}}, {vec} %m, {vec} %c)",
            "div": f"fdiv {vec} %m, %a{{i}}",  # the kernel's own mix: a multiply, an add
            "mul/add": f"fmul {vec} %a{{i}}, %m|fadd {vec} %a{{i}}, %c"}[op]
    lines += [f"  %n{i} = " + body.split("|")[i % 2 if "|" in body else 0].format(i=i)
              for i in range(CHAINS)]
    lines += ["  %i1 = add i64 %i, 1", "  %done = icmp eq i64 %i1, %reps",
              "  br i1 %done, label %exit, label %loop", "exit:",
              f"  %s0 = fadd {vec} %n0, zeroinitializer"]
    # the sum reads the last values (%n), so the loop keeps nothing but its accumulators: had
    # it read the phis (%a), each iteration would keep the previous ones too, spilled to the
    # stack (12 stores and 14 register moves an iteration, a third of the FMA peak)
    lines += [f"  %s{i} = fadd {vec} %s{i - 1}, %n{i}" for i in range(1, CHAINS)]
    lines += [f"  %r = extractelement {vec} %s{CHAINS - 1}, i32 0", "  ret double %r", "}"]
    return "\n".join(lines)


class Probe:
    """A probe compiled for this CPU by LLVM (llvmlite, numba's own), callable with ctypes.

    Written in IR so that nothing but the instruction measured runs: numba's own loops keep
    such accumulators in memory (a store-bound probe) or in scalar registers.
    """

    def __init__(self, op: str) -> None:
        import ctypes

        import llvmlite.binding as llvm

        llvm.initialize_native_target()
        llvm.initialize_native_asmprinter()
        machine = llvm.Target.from_default_triple().create_target_machine(
            cpu=llvm.get_host_cpu_name(), features=llvm.get_host_cpu_features().flatten(),
            opt=2)
        module = llvm.parse_assembly(_probe_ir(op))
        module.verify()
        self.asm = machine.emit_assembly(module)
        self._engine = llvm.create_mcjit_compiler(module, machine)
        self._engine.finalize_object()
        kind = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_int64, ctypes.c_double,
                                ctypes.c_double, ctypes.c_double)
        self._call = kind(self._engine.get_function_address("probe"))
        self.ops_per_rep = CHAINS * _LANES * (2 if op == "fma" else 1)

    def __call__(self, reps: int) -> float:
        return float(self._call(reps, 1.0, 0.9999999, 1e-9))


def rate(op: str, seconds: float) -> float:
    """Operations per second of the ``op`` probe on one core."""
    probe = Probe(op)
    reps = 1000
    while True:
        t0 = time.perf_counter()
        probe(reps)
        elapsed = time.perf_counter() - t0
        if elapsed > seconds:
            return reps * probe.ops_per_rep / elapsed
        reps *= 4


def on_every_core(op: str, seconds: float) -> float:
    """The same on every core at once: one process a core, their rates summed."""
    import multiprocessing as mp

    cores = len(os.sched_getaffinity(0))
    with mp.get_context("spawn").Pool(cores) as pool:
        return sum(pool.starmap(rate, [(op, seconds)] * cores))


def kernel_rate(case: str, batch: int, seconds: float, arithmetic: str) -> float:
    """Trajectory-steps/s of the batch stepper (all cores) in one arithmetic, best of a few
    windows."""
    from blade_rig_sim.model.presets import preset
    from blade_rig_sim.stepping.batch import BatchStepper

    stepper = BatchStepper(preset(case), batch, arithmetic=arithmetic)  # type: ignore[arg-type]
    stepper.reinit(phi=np.linspace(-0.5, 0.5, batch))
    stepper.advance(1)
    best, steps = 0.0, 200
    deadline = time.perf_counter() + 3 * seconds
    while time.perf_counter() < deadline:
        t0 = time.perf_counter()
        stepper.advance(steps)
        best = max(best, batch * steps / (time.perf_counter() - t0))
    return best


def nominal_clock_ghz() -> float:
    """The cores' clock as ``/proc/cpuinfo`` states it [GHz] (the highest): nominal, in a VM."""
    with open("/proc/cpuinfo") as f:
        mhz = [float(line.split(":")[1]) for line in f if line.startswith("cpu MHz")]
    return max(mhz) / 1e3


_CLOCK_IR = """define i64 @probe(i64 %reps, i64 %k) {
entry:
  br label %loop
loop:
  %i = phi i64 [ 0, %entry ], [ %i1, %loop ]
  %x = phi i64 [ 0, %entry ], [ %x8, %loop ]
""" + "".join(f"  %x{j + 1} = call i64 asm \"add $2, $0\", \"=r,0,r\"(i64 %x{j or ''}, i64 %k)\n"
              for j in range(8)) + """  %i1 = add i64 %i, 1
  %done = icmp eq i64 %i1, %reps
  br i1 %done, label %exit, label %loop
exit:
  ret i64 %x8
}"""


def clock_ghz(seconds: float) -> float:
    """The core's clock, measured [GHz]: dependent integer adds, one a cycle.

    Eight a loop iteration, each on the last one's result, in inline assembly so that LLVM
    cannot fold the chain; the loop's own counter runs beside them on another port.
    """
    import ctypes

    import llvmlite.binding as llvm

    llvm.initialize_native_target()
    llvm.initialize_native_asmprinter()
    llvm.initialize_native_asmparser()
    machine = llvm.Target.from_default_triple().create_target_machine(opt=2)
    module = llvm.parse_assembly(_CLOCK_IR)
    engine = llvm.create_mcjit_compiler(module, machine)
    engine.finalize_object()
    call = ctypes.CFUNCTYPE(ctypes.c_int64, ctypes.c_int64, ctypes.c_int64)(
        engine.get_function_address("probe"))
    reps = 1000
    while True:
        t0 = time.perf_counter()
        call(reps, 3)
        elapsed = time.perf_counter() - t0
        if elapsed > seconds:
            return reps * 8 / elapsed / 1e9
        reps *= 4


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", default="C")
    parser.add_argument("--batch", type=int, default=4096)
    parser.add_argument("--seconds", type=float, default=2.0)
    args = parser.parse_args(argv)
    work = step_work(onera=args.case != "A")
    flops = work["add/mul"] + work["div"]
    asm = Probe("fma").asm
    cores = len(os.sched_getaffinity(0))
    ghz = clock_ghz(args.seconds)
    nominal = cores * 2 * _LANES * 2 * ghz * 1e9  # 2 FMA pipes (Zen 3), 4 lanes, 2 flops
    fma_one = rate("fma", args.seconds)
    fma_all = on_every_core("fma", args.seconds)
    addmul_all = on_every_core("mul/add", args.seconds)
    div_all = on_every_core("div", args.seconds)
    out: dict[str, object] = {
        "case": args.case, "work_per_step": dict(work), "flops_per_step": flops,
        "cores": cores, "clock_ghz_measured": round(ghz, 3),
        "clock_ghz_nominal": round(nominal_clock_ghz(), 3),
        "probe_is_ymm_fma": "vfmadd213pd\t%ymm" in asm or "vfmadd231pd\t%ymm" in asm,
        "peak_at_measured_clock_gflops": round(nominal / 1e9, 1),
        "peak_measured_gflops_one_core": round(fma_one / 1e9, 1),
        "peak_measured_gflops": round(fma_all / 1e9, 1),
        "div_peak_measured_gdivs": round(div_all / 1e9, 2),
        "mul_add_peak_measured_gflops": round(addmul_all / 1e9, 1),
    }
    for arithmetic in ARITHMETIC:  # the work counted is the same: an FMA is two FLOPs
        steps = kernel_rate(args.case, args.batch, args.seconds, arithmetic)
        achieved = steps * flops
        divides = steps * work["div"]
        out[f"kernel_{arithmetic}"] = {
            "traj_steps_per_s": round(steps),
            "gflops": round(achieved / 1e9, 1),
            "fraction_of_fma_peak": round(achieved / fma_all, 3),
            "fraction_of_mul_add_peak": round(achieved / addmul_all, 3),
            "gdivs": round(divides / 1e9, 3),
            "fraction_of_div_peak": round(divides / div_all, 3),
        }
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
