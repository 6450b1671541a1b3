"""[learn.network] kernels = "portable": ATen's default kernels and MKL's conditional
reproducibility, as torch itself reports them, and the same bytes as setting the
two variables by hand."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("torch")

CONFIG = """
[scene]
observation = "features"
[learn]
max_episodes = 40
min_episodes = 40
[learn.network]
hidden_units = 8
hidden_layers = 1
learning_starts = 16
{extra}
"""


def train(tmp_path: Path, name: str, extra: str, env: dict[str, str]) -> tuple[dict, bytes]:
    cfg = tmp_path / f"{name}.toml"
    cfg.write_text(CONFIG.format(extra=extra))
    clean = {k: v for k, v in os.environ.items() if k not in ("ATEN_CPU_CAPABILITY", "MKL_CBWR")}
    out = subprocess.run(
        [sys.executable, "-m", "uarm_tui", "train", "--agent", "dqn", "--seed", "3", "--config", str(cfg), "--name", name,
         "--out-dir", str(tmp_path), "--no-replays", "--quiet"],
        capture_output=True, text=True, env={**clean, **env}, timeout=300,
    )
    assert out.returncode == 0, out.stderr
    import numpy as np

    with np.load(tmp_path / f"{name}.npz", allow_pickle=False) as z:
        manifest = json.loads(bytes(z["manifest"]).decode())
        weights = z["online"].tobytes()
    return manifest, weights


def test_portable_kernels_are_what_torch_reports_and_match_the_variables_set_by_hand(tmp_path):
    manifest, weights = train(tmp_path, "portable", 'kernels = "portable"', {})
    k = manifest["kernels"]
    assert (k["aten_cpu_capability"], k["ATEN_CPU_CAPABILITY"], k["MKL_CBWR"]) == ("DEFAULT", "default", "COMPATIBLE")
    by_hand, by_hand_weights = train(tmp_path, "by-hand", "", {"ATEN_CPU_CAPABILITY": "default", "MKL_CBWR": "COMPATIBLE"})
    assert by_hand["kernels"]["aten_cpu_capability"] == "DEFAULT"
    assert by_hand_weights == weights


def test_portable_kernels_are_refused_once_torch_runs_other_kernels():
    code = (
        "import torch\n"
        "from uarm_tui.errors import UarmError\n"
        "from uarm_tui.learn.function_values import require_torch\n"
        "print(torch.backends.cpu.get_cpu_capability())\n"
        "try:\n    require_torch('portable')\nexcept UarmError as e:\n    print(e)\n"
        "else:\n    print('accepted')\n"
    )
    clean = {k: v for k, v in os.environ.items() if k not in ("ATEN_CPU_CAPABILITY", "MKL_CBWR")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=clean, timeout=120)
    capability, _, answer = out.stdout.partition("\n")
    if capability == "DEFAULT":
        pytest.skip("this CPU's native kernels are ATen's default ones")
    assert "must be chosen before torch loads" in answer and "ATEN_CPU_CAPABILITY=default" in answer, out.stdout + out.stderr
