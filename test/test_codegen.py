"""The compiled functions: the same numbers as CasADi's virtual machine, and a cache key that changes
with everything the library depends on (core/solvers/codegen.py)."""

import casadi as ca
import numpy as np

from dcc_planner_ros.core.solvers import codegen


def test_the_cache_key_changes_with_the_code_the_flags_and_the_optimisation():
    code = "double f(double x) { return x * x + 1.0; }"
    cmd = codegen.compile_command("gcc", "-O1")
    key = codegen.library_key(code, cmd)
    assert key == codegen.library_key(code, list(cmd))                        # the same: the same library
    assert key != codegen.library_key(code + " ", cmd)                         # other source
    assert key != codegen.library_key(code, codegen.compile_command("gcc", "-O2"))
    assert key != codegen.library_key(code, cmd + ["-march=native"])           # an instruction set asked
    assert key != codegen.library_key(code, [c for c in cmd if c != "-ffp-contract=off"])
    assert "-march=native" not in cmd and "-ffp-contract=off" in cmd


def test_a_compiled_function_gives_the_virtual_machines_numbers_bit_for_bit(tmp_path, monkeypatch):
    """Without -march and with no fused multiply-add, the compiled code rounds as the virtual machine
    does: the same doubles, not only close ones."""
    monkeypatch.setenv("DCC_PLANNER_CACHE", str(tmp_path))
    x = ca.SX.sym("x", 3)
    y = ca.vertcat(x[0] * x[1] + x[2], ca.sin(x[0]) * x[2] - x[1] * x[1], ca.sqrt(x[0] * x[0] + x[2]))
    f = ca.Function("codegen_probe", [x], [y])
    compiled, = codegen.compile_functions([f], "codegen_probe")
    rng = np.random.default_rng(1)
    for point in rng.uniform(0.1, 3.0, (200, 3)):
        np.testing.assert_array_equal(np.asarray(compiled(point)), np.asarray(f(point)))
    assert len(list(tmp_path.glob("codegen_probe_*.so"))) == 1


def test_an_interval_of_the_problem_compiled_for_two_instruction_sets_gives_the_same_doubles(
        tmp_path, monkeypatch, icub, icub_settings, icub_symbolic, standing_references):
    """One interval's rows and cost (the NLP's building block), compiled for the x86-64 baseline and
    for x86-64-v3 (AVX2 and FMA, where the CPU has them), give the virtual machine's doubles."""
    import platform
    import subprocess

    import pytest

    from dcc_planner_ros.core.planning.planner_state import standing_state
    from dcc_planner_ros.core.problem.ocp import DCCProblem
    if platform.machine() != "x86_64":
        pytest.skip("the instruction sets compared are x86-64's")
    flags = open("/proc/cpuinfo").read()
    monkeypatch.setenv("DCC_PLANNER_CACHE", str(tmp_path))
    P = DCCProblem(icub, icub_settings.replace(**{"horizon.knots": 2, "solver.derivatives": "casadi"}),
                   icub_symbolic)
    chi = standing_state(P)
    refs = standing_references(P, chi, com_velocity=(0.1, 0.0, 0.0)).vector()
    rng = np.random.default_rng(5)
    sets = [("baseline", codegen.COMPILE_FLAGS)]
    if all(f in flags.split() for f in ("avx2", "fma")):
        sets.append(("x86-64-v3", codegen.COMPILE_FLAGS + ("-march=x86-64-v3",)))
    assert subprocess.run(["gcc", "--version"], capture_output=True).returncode == 0
    compiled = {name: codegen.compile_functions([P.interval], f"interval_{name.replace('-', '_')}", flags=f)[0]
                for name, f in sets}
    for _ in range(20):
        x = chi + 1e-2 * rng.standard_normal(P.nx)
        x1 = chi + 1e-2 * rng.standard_normal(P.nx)
        u = 1e-1 * rng.standard_normal(P.nu)
        vm = [np.asarray(v) for v in P.interval(x, u, x1, refs, P.knot_weights[-1])]
        for name, f in compiled.items():
            for a, b in zip(f(x, u, x1, refs, P.knot_weights[-1]), vm):
                np.testing.assert_array_equal(np.asarray(a), b, err_msg=name)
