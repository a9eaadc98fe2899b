"""A run's provenance names the CPU and the kernels torch chose, which decide its last digits."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys

import pytest

from deimos.provenance import code_version, cpu_kernels, cpu_model


def test_the_kernels_recorded_are_the_ones_torch_runs() -> None:
    import torch

    code = code_version()
    assert code["cpu_kernels"] == cpu_kernels() == torch.backends.cpu.get_cpu_capability()
    assert code["cpu"] == cpu_model()
    if platform.machine().lower() in ("x86_64", "amd64"):
        assert code["cpu_kernels"] == "AVX2"  # tests/conftest.py sets ATEN_CPU_CAPABILITY=avx2


def test_torchs_own_setting_changes_what_is_recorded() -> None:
    probe = "import json, deimos.provenance as p; print(json.dumps(p.code_version()))"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          check=True, env={**os.environ, "ATEN_CPU_CAPABILITY": "default"})
    assert json.loads(done.stdout)["cpu_kernels"] == "DEFAULT"


@pytest.mark.skipif(not os.path.isfile("/proc/cpuinfo"), reason="no /proc/cpuinfo")
def test_the_cpu_is_cpuinfos_model_name() -> None:
    with open("/proc/cpuinfo", encoding="utf-8") as f:
        names = [line.split(":", 1)[1].strip() for line in f if line.startswith("model name")]
    # Without a model name (e.g. some ARM kernels), the platform's name or None stands in.
    assert cpu_model() == (names[0] if names and names[0] else platform.processor() or None)
