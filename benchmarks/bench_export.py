"""Cost of one step of the exported C regulator, against the Python ``step()`` it mirrors.

Run by hand: ``python benchmarks/bench_export.py``.  For the paper's arm and the UR5
(each with a 1 ms sampled regulator) the generated module is compiled with ``cc -O2``
into a small C timing harness (``clock_gettime`` around 10⁶ calls, the input changing
every call so nothing is hoisted), and ``SampledProposition1.step()`` is timed in this
same process as the baseline.  The harness is built in a temporary folder.
"""

from __future__ import annotations

import subprocess
import tempfile
import time
from importlib import resources
from pathlib import Path

import numpy as np

import rled
from common import machine
from rled.control.sampled import SampledProposition1
from rled.export.c_code import scenario_module

HARNESS = """#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "{p}.h"
int main(void)
{{
    {p}_state s;
    {p}_real q[{n}], dq[{n}], u[{n}];
    volatile {p}_real sink = 0;
    struct timespec a, b;
    long k;
    int i;
    for (i = 0; i < {n}; ++i) {{ q[i] = 0.1 * i; dq[i] = 0.01 * i; }}
    {p}_init(&s);
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (k = 0; k < 1000000L; ++k) {{
        q[0] += ({p}_real)1e-7;
        {p}_step(&s, q, dq, u);
        sink += u[0];
    }}
    clock_gettime(CLOCK_MONOTONIC, &b);
    printf("%.2f\\n", ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / 1e6);
    return 0;
}}
"""


def c_step_ns(sc: rled.Scenario, precision: str, folder: Path) -> float:
    module = scenario_module(sc, prefix="reg", precision=precision)
    for name, text in module.files().items():
        (folder / name).write_text(text)
    (folder / "main.c").write_text(HARNESS.format(p="reg", n=sc.plant.n))
    exe = folder / "bench"
    subprocess.run(
        ["cc", "-std=c99", "-O2", "-o", str(exe), str(folder / "main.c"), str(folder / "reg.c")],
        check=True,
    )
    return min(float(subprocess.run([str(exe)], capture_output=True, text=True,
                                    check=True).stdout) for _ in range(3))  # fmt: skip


def python_step_ns(sc: rled.Scenario, count: int = 50_000) -> float:
    reg = SampledProposition1(sc.controller, 1e-3)
    q, dq = np.linspace(0.0, 0.5, sc.plant.n), np.full(sc.plant.n, 0.01)
    start = time.perf_counter()
    for _ in range(count):
        reg.step(q, dq)
    return (time.perf_counter() - start) / count * 1e9


def main() -> None:
    print(machine())
    folder = Path(str(resources.files("rled") / "scenarios"))
    print(f"{'robot':<8} {'Python step() [ns]':>19} {'C double [ns]':>14} {'C single [ns]':>14}")
    for name in ("paper", "ur5"):
        text = rled.embedded_scenarios()[name].replace(
            "[controller]", "[controller]\nsample_time = 0.001", 1
        )
        sc = rled.parse_scenario(text, name=name, base_dir=folder)
        with tempfile.TemporaryDirectory() as tmp:
            double = c_step_ns(sc, "double", Path(tmp))
            single = c_step_ns(sc, "single", Path(tmp))
        py = python_step_ns(sc)
        print(
            f"{name:<8} {py:>19.0f} {double:>8.1f} ({py / double:.0f}x) "
            f"{single:>6.1f} ({py / single:.0f}x)"
        )


if __name__ == "__main__":
    main()
