"""``uarm-tui tui`` (and bare ``uarm-tui``): every bad input is one line and exit 2,
found before Textual takes over the terminal (Textual is not even imported)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TABLE = ROOT / "saved_tables" / "default.npz"


def run_cli(*args: str, cwd: Path = ROOT) -> tuple[int, str, bool]:
    """Exit status, stderr, and whether textual got imported (in a fresh interpreter, no terminal)."""
    code = (
        "import sys\n"
        "from uarm_tui.cli import main\n"
        "try:\n"
        f"    rc = main({list(args)!r})\n"
        "except SystemExit as exc:\n"
        "    rc = exc.code\n"
        "print('TEXTUAL' if 'textual' in sys.modules else 'NO-TEXTUAL')\n"
        "sys.exit(rc)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=cwd, stdin=subprocess.DEVNULL, timeout=120)
    return out.returncode, out.stderr, "NO-TEXTUAL" in out.stdout


@pytest.mark.parametrize(
    "args, words",
    [
        (("tui", "--seed", "-1"), "--seed"),
        (("--seed", "x"), "--seed"),
        (("tui", "--table", "missing.npz"), "missing.npz: no such file"),
        (("--table", "README.md"), "README.md"),
        (("tui", "--config", "nope.toml"), "nope.toml"),
        (("tui", "--agent", "nope"), "--agent"),
    ],
)
def test_bad_input_is_one_line_and_exit_2_without_textual(args, words):
    rc, err, no_textual = run_cli(*args)
    assert rc == 2 and no_textual
    assert err.count("\n") == 1 and "Traceback" not in err and words in err, err


def test_a_table_for_another_scene_is_refused(tmp_path):
    config = tmp_path / "scene.toml"
    config.write_text("[scene]\nmax_actions = 60\n")
    rc, err, no_textual = run_cli("tui", "--config", str(config), "--table", str(TABLE))
    assert rc == 2 and no_textual and "made for the default scene, not for" in err and err.count("\n") == 1


def test_good_input_still_needs_a_terminal(tmp_path):
    rc, err, no_textual = run_cli("--table", str(TABLE), "--seed", "3", cwd=tmp_path)
    assert rc == 2 and no_textual and "needs a terminal" in err and err.count("\n") == 1


def test_stderr_redirected_is_refused_in_one_line(tmp_path):
    """Textual draws on stderr: with stdin and stdout a terminal but ``2>log``, the
    dashboard would run blind, so it refuses (and the one line lands in the log)."""
    import os

    code = (
        "import sys\n"
        "from uarm_tui.cli import main\n"
        "try:\n"
        f"    rc = main(['--table', {str(TABLE)!r}])\n"
        "except SystemExit as exc:\n"
        "    rc = exc.code\n"
        "print('TEXTUAL' if 'textual' in sys.modules else 'NO-TEXTUAL')\n"
        "sys.exit(rc)\n"
    )
    controller, terminal = os.openpty()
    log = tmp_path / "log"
    try:
        with log.open("w") as err:
            out = subprocess.run([sys.executable, "-c", code], stdin=terminal, stdout=terminal, stderr=err, cwd=tmp_path, timeout=120)
        os.close(terminal)
        shown = b""
        while True:
            try:
                chunk = os.read(controller, 4096)
            except OSError:
                break
            if not chunk:
                break
            shown += chunk
    finally:
        os.close(controller)
    text = log.read_text()
    assert out.returncode == 2 and text.count("\n") == 1, text
    assert "needs a terminal, but stderr is not one" in text and "Traceback" not in text
    assert b"NO-TEXTUAL" in shown
