"""``uarm-tui replay``: --verify, --print, --frames, --list and the one-line errors."""

from __future__ import annotations

import json
import sys
import types
from pathlib import Path

from uarm_tui.sim.interface import Outcome

import pytest

from uarm_tui.cli import main
from uarm_tui.learn.config import LearnConfig
from uarm_tui.learn.episode import StepRecord
from uarm_tui.learn.run import TrainingRun
from uarm_tui.replay.frames import step_snapshot
from uarm_tui.replay.recorder import ReplayRecorder
from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import scene_from_mapping
from uarm_tui.sim.env import PickPlaceEnv
from uarm_tui.sim.render import draw
from uarm_tui.learn.run_state import RunState


def train_with_replays(directory: Path, agent: str = "qlearning", budget: int | None = None, every: int | None = None) -> list[Path]:
    env = PickPlaceEnv()
    learn = LearnConfig()
    trainer = TrainingRun(env, RunState(learn, 0, agent))
    rec = ReplayRecorder(directory, scene=env.scene, learn=learn, seed=0, agent=agent, every=every)
    for r in trainer.episodes(budget, record=lambda k: rec.wants(k, trainer.progress.first_success is not None)):
        rec.after_episode(trainer, r)
    rec.save(trainer.test_episode(record=True), "test", episode=trainer.progress.episodes)
    return rec.saved


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    return train_with_replays(tmp_path_factory.mktemp("replays"), every=600)


@pytest.fixture(scope="module")
def random_recorded(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    return train_with_replays(tmp_path_factory.mktemp("random"), agent="random", budget=40, every=10)


def run(capsys: pytest.CaptureFixture, *argv: str) -> tuple[int, str, str]:
    code = main(["replay", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def lines_of(path: Path) -> list[dict]:
    return [json.loads(x) for x in path.read_text().splitlines()]


def write_lines(path: Path, lines: list[dict]) -> Path:
    path.write_text("".join(json.dumps(x) + "\n" for x in lines))
    return path


def test_training_records_the_default_replays(recorded: list[Path]) -> None:
    tags = [lines_of(p)[0]["tag"] for p in recorded]
    assert {"first-success", "first-optimal", "test", "every"} <= set(tags)
    assert sum(t == "first-success" for t in tags) == 1


def test_verify_passes_on_recorded_episodes(capsys, recorded: list[Path], random_recorded: list[Path]) -> None:
    for p in recorded + random_recorded:
        code, out, err = run(capsys, str(p), "--verify")
        assert code == 0, out
        assert out.startswith(f"{p}: OK: all ") and out.count("\n") == 1 and err == ""


def _tamper_reward(src: Path, dst: Path) -> tuple[Path, int]:
    lines = lines_of(src)
    k = len(lines) // 2  # a middle step
    lines[k]["reward"] += 1.0
    lines[0]["outcome"]["return"] = sum(s["reward"] for s in lines[1:])  # keep the file self-consistent
    return write_lines(dst, lines), lines[k]["index"]


def test_verify_catches_a_tampered_reward(capsys, recorded: list[Path], tmp_path: Path) -> None:
    for p in recorded:
        bad, step = _tamper_reward(p, tmp_path / p.name)
        code, out, _ = run(capsys, str(bad), "--verify")
        assert code == 1
        assert f"MISMATCH at step {step}: reward differs" in out


def test_verify_catches_a_moved_gripper_and_a_changed_choice(capsys, recorded: list[Path], tmp_path: Path) -> None:
    lines = lines_of(recorded[0])
    lines[1]["gripper"][0] += 1e-6
    code, out, _ = run(capsys, str(write_lines(tmp_path / "moved.jsonl", lines)), "--verify")
    assert code == 1 and "step 1: gripper differs" in out
    lines = lines_of(recorded[0])
    lines[1]["q_values"] = [0.0] * len(lines[1]["q_values"])  # the agent would have chosen otherwise
    lines[1]["q_values"][(lines[1]["action"] + 1) % len(lines[1]["q_values"])] = 1.0
    code, out, _ = run(capsys, str(write_lines(tmp_path / "choice.jsonl", lines)), "--verify")
    assert code == 1 and "step 1: action differs" in out


def test_reward_tampered_alone_is_a_load_error(capsys, recorded: list[Path], tmp_path: Path) -> None:
    lines = lines_of(recorded[0])
    lines[2]["reward"] += 1.0
    code, out, err = run(capsys, str(write_lines(tmp_path / "t.jsonl", lines)), "--verify")
    assert code == 2 and out == ""
    assert err.startswith("uarm-tui: error: ") and "line 1: outcome.return is" in err and err.count("\n") == 1


def _bad_files(src: Path, d: Path) -> dict[str, tuple[Path, str]]:
    data = src.read_bytes()
    lines = lines_of(src)
    header_gone = [dict(lines[0], version=99)] + lines[1:]
    missing = [lines[0], {k: v for k, v in lines[1].items() if k != "rule"}] + lines[2:]
    (d / "dir.jsonl").mkdir()
    files = {
        "truncated": (d / "truncated.jsonl", data[: len(data) * 2 // 3], "truncated"),
        "no-newline": (d / "nonl.jsonl", data[:-1], "truncated"),
        "corrupt": (d / "corrupt.jsonl", data.replace(b'"rule":', b'"rule"', 1), "line 1: corrupt JSON"),
        "version": (d / "version.jsonl", None, "line 1: replay format version 99 is newer"),
        "missing": (d / "missing.jsonl", None, "line 2: missing field 'rule'"),
        "csv": (d / "episodes.csv", b"episode,reward\n1,-10\n", "line 1: not a uarm-tui replay"),
        "binary": (d / "junk.jsonl", bytes(range(256)), "line 1: not a uarm-tui replay"),
        "empty": (d / "empty.jsonl", b"", "line 1: empty file"),
    }
    out = {}
    for name, (path, content, expected) in files.items():
        if name == "version":
            write_lines(path, header_gone)
        elif name == "missing":
            write_lines(path, missing)
        else:
            path.write_bytes(content)
        out[name] = (path, expected)
    out["directory"] = (d / "dir.jsonl", "is a directory, not a replay file")
    out["absent"] = (d / "absent.jsonl", "no such file")
    return out


@pytest.mark.parametrize("flags", [["--print"], ["--verify"], []])
def test_bad_files_get_one_line_and_exit_2(capsys, recorded: list[Path], tmp_path: Path, flags: list[str]) -> None:
    for name, (path, expected) in _bad_files(recorded[0], tmp_path).items():
        code, out, err = run(capsys, str(path), *flags)
        assert code == 2, name
        assert out == "" and err.count("\n") == 1 and "Traceback" not in err, (name, err)
        assert err.startswith(f"uarm-tui: error: {path}: ") and expected in err, (name, err)


def test_print_shows_the_episode_from_the_file(capsys, recorded: list[Path]) -> None:
    for p in recorded:
        code, out, _ = run(capsys, str(p), "--print", "--width", "160")
        assert code == 0
        lines = lines_of(p)
        header, steps = lines[0], lines[1:]
        o = header["outcome"]
        assert str(Outcome.of(o["success"], o["truncated"])) in out
        assert f"return {o['return']:+g}, {o['actions']} actions" in out
        assert header["scene_digest"] in out and header["tag"] in out and f"seed {header['seed']}" in out
        rows = [ln for ln in out.splitlines() if ln.strip()[:1].isdigit()]
        for s in steps:
            row = next(r for r in rows if r.split()[0] == str(s["index"]))
            words = s["rule_name"].replace("_", " ")
            assert s["label"] in row and f"{s['reward']:+g}" in row and words in row and s["object_status"].replace("_", " ") in row
            assert ("yes" if s["explored"] else "no") in row
        scene = scene_from_mapping(header["scene"])
        final = draw(scene, step_snapshot(_record(steps[-1])))
        for drawn in final[1:-1]:
            assert drawn.rstrip() in out


def _record(s: dict) -> StepRecord:
    """A step line as a StepRecord, by plain JSON reading (not the loader under test)."""
    fields = {k: v for k, v in s.items() if k != "gripper_level"}
    fields["gripper"] = tuple(s["gripper"])
    fields["object"] = None if s["object"] is None else tuple(s["object"])
    fields["bin"] = tuple(s["bin"])
    fields["q_values"] = tuple(s["q_values"])
    fields["path"] = tuple(tuple(p) for p in s["path"])
    return StepRecord(**fields)


def test_frames_draw_every_step(capsys, recorded: list[Path]) -> None:
    p = recorded[0]
    code, out, _ = run(capsys, str(p), "--frames")
    steps = lines_of(p)[1:]
    assert code == 0
    assert "start" in out
    for s in steps:
        assert f"after step {s['index']}: {s['label']}" in out
    assert out.count("top view") == len(steps) + 1


def test_no_flag_prints_when_not_a_terminal(capsys, recorded: list[Path]) -> None:
    code, out, _ = run(capsys, str(recorded[0]))
    code2, out2, _ = run(capsys, str(recorded[0]), "--print")
    assert code == code2 == 0 and out == out2 and "steps" in out


def test_no_flag_opens_the_dashboard_on_a_terminal(capsys, monkeypatch, recorded: list[Path]) -> None:
    opened = []
    fake = types.ModuleType("uarm_tui.ui.app")
    fake.run_replay = lambda path: opened.append(Path(path)) or 0  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "uarm_tui.ui.app", fake)
    monkeypatch.setattr("uarm_tui.commands.common.not_terminals", lambda: [])
    code, out, _ = run(capsys, str(recorded[0]))
    assert code == 0 and opened == [recorded[0]] and out == ""


def test_no_flag_prints_when_stderr_is_not_a_terminal(capsys, monkeypatch, recorded: list[Path]) -> None:
    """``replay X 2>log``: the stepper would draw into the file, so it prints instead."""
    opened = []
    fake = types.ModuleType("uarm_tui.ui.app")
    fake.run_replay = lambda path: opened.append(Path(path)) or 0  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "uarm_tui.ui.app", fake)
    monkeypatch.setattr("uarm_tui.commands.common.not_terminals", lambda: ["stderr"])
    code, out, _ = run(capsys, str(recorded[0]))
    assert code == 0 and opened == [] and "steps" in out


def test_no_flag_prints_when_the_dashboard_is_missing(capsys, monkeypatch, recorded: list[Path]) -> None:
    monkeypatch.setitem(sys.modules, "uarm_tui.ui.app", None)  # import raises ImportError
    monkeypatch.setattr("uarm_tui.commands.common.not_terminals", lambda: [])
    code, out, _ = run(capsys, str(recorded[0]))
    assert code == 0 and "steps" in out


def test_list_shows_valid_replays_and_flags_invalid_ones(capsys, recorded: list[Path], tmp_path: Path) -> None:
    d = recorded[0].parent
    (d / "broken.jsonl").write_bytes(recorded[0].read_bytes()[:100])
    (d / f".{recorded[0].name}.tmp-abcd").write_bytes(b"partial")
    (d / "notes.txt").write_text("not a replay, not listed")
    try:
        code, out, err = run(capsys, "--list", str(d), "--width", "160")
    finally:
        for name in ("broken.jsonl", f".{recorded[0].name}.tmp-abcd", "notes.txt"):
            (d / name).unlink()
    assert code == 0 and err == ""
    for p in recorded:
        h = lines_of(p)[0]
        row = next(ln for ln in out.splitlines() if p.name in ln)
        assert str(h["episode"]) in row and h["agent"] in row and f"{h['outcome']['return']:+g}" in row
        assert str(h["outcome"]["actions"]) in row and h["created"][:10] in row
    invalid = [ln for ln in out.splitlines() if ln.startswith("invalid:")]
    assert len(invalid) == 1 and "broken.jsonl: line 1: truncated" in invalid[0]
    assert ".tmp-" not in out and "notes.txt" not in out


def test_list_errors_and_empty_directory(capsys, tmp_path: Path) -> None:
    code, out, err = run(capsys, "--list", str(tmp_path / "nowhere"))
    assert code == 2 and err.strip() == f"uarm-tui: error: {tmp_path / 'nowhere'}: no such directory"
    empty = tmp_path / ("a-long-folder-name-" * 5)  # longer than 80 columns: the path is never broken
    empty.mkdir()
    code, out, err = run(capsys, "--list", str(empty))
    assert code == 0 and out.strip() == f"no replays in {empty}"


def test_usage_errors(capsys, recorded: list[Path]) -> None:
    code, _, err = run(capsys)
    assert code == 2 and "give a replay file PATH, or --list [DIR]" in err
    code, _, err = run(capsys, str(recorded[0]), "--list")
    assert code == 2 and "--list takes only a directory" in err


def test_scene_of_another_size_replays_too(capsys, tmp_path: Path) -> None:
    """Nothing in the format assumes the default scene's 62 actions."""
    scene = SceneConfig(x_range=(-0.34, -0.20), max_actions=30)
    env = PickPlaceEnv(scene)
    learn = LearnConfig(min_episodes=0, max_episodes=300)
    trainer = TrainingRun(env, RunState(learn, 3))
    rec = ReplayRecorder(tmp_path, scene=scene, learn=learn, seed=3, agent="qlearning", every=50)
    for r in trainer.episodes(120, record=lambda k: rec.wants(k, trainer.progress.first_success is not None)):
        rec.after_episode(trainer, r)
    assert rec.saved
    for p in rec.saved:
        assert len(lines_of(p)[1]["q_values"]) == env.action_space.n != 62
        assert run(capsys, str(p), "--verify")[0] == 0


def _fit(out: str, width: int) -> None:
    """Every line within ``width`` columns, and no cell cut short."""
    assert all(len(ln) <= width for ln in out.splitlines()), max(out.splitlines(), key=len)
    assert "…" not in out


def test_print_fits_80_columns_when_piped_and_explains_its_abbreviation(capsys, recorded: list[Path]) -> None:
    """Piped (capsys is no terminal), --print is 80 columns wide; every step's label,
    reward, rule in words and positions are whole, and L1 is explained once."""
    for p in recorded:
        code, out, _ = run(capsys, str(p), "--print")
        assert code == 0
        _fit(out, 80)
        steps = lines_of(p)[1:]
        for s in steps:
            assert s["label"] in out and s["rule_name"].replace("_", " ") in out
        assert "_" not in out[out.index("steps"):out.index("height level")]  # no identifiers in the steps
        assert out.count("the gripper's height level") == 1 and " L1 " in out


@pytest.mark.parametrize("width", [60, 100, 200])
def test_print_and_list_fit_the_width_asked_for(capsys, recorded: list[Path], width: int) -> None:
    code, out, _ = run(capsys, str(recorded[0]), "--print", "--width", str(width))
    assert code == 0
    _fit(out, width)
    code, out, _ = run(capsys, "--list", str(recorded[0].parent), "--width", str(width))
    assert code == 0
    _fit(out, width)
    for p in recorded:
        assert p.name in out


def test_a_fine_lattice_replay_fits_80_columns(capsys, tmp_path: Path) -> None:
    """A fine lattice (15 levels, relative moves): two lines per step, 80 columns."""
    from uarm_tui.commands.common import build_scene, read_config

    config = Path(__file__).resolve().parents[1] / "scenes" / "fine.toml"
    scene = build_scene(types.SimpleNamespace(config=config), read_config(config)[0])
    env = PickPlaceEnv(scene)
    learn = LearnConfig(min_episodes=0, max_episodes=5)
    trainer = TrainingRun(env, RunState(learn, 0))
    rec = ReplayRecorder(tmp_path, scene=scene, learn=learn, seed=0, agent="qlearning")
    rec.save(trainer.test_episode(record=True), "test", episode=0)
    code, out, _ = run(capsys, str(rec.saved[0]), "--print")
    assert code == 0 and " L14 open; object standing " in out
    _fit(out, 80)


def test_numbers_in_the_header_have_separators(capsys, recorded: list[Path]) -> None:
    test = next(p for p in recorded if "-test" in p.name)
    code, out, _ = run(capsys, str(test), "--print")
    episodes = lines_of(test)[0]["episode"]
    assert episodes >= 1000 and f"greedy test after {episodes:,} training episodes" in out


def test_verify_names_the_failure_in_words(capsys, random_recorded: list[Path]) -> None:
    failed = [p for p in random_recorded if not lines_of(p)[0]["outcome"]["success"]]
    assert failed
    for p in failed:
        code, out, _ = run(capsys, str(p), "--verify")
        rule = lines_of(p)[0]["outcome"]["rule_name"]
        assert code == 0 and f"no success ({rule.replace('_', ' ')})" in out, out
