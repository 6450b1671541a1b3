"""Every reachable transition of a scene, as a digest per (observation, action), to
compare two versions of the simulator bit for bit.

Run:  python bench/dump_transitions.py default fine wide --out /tmp/new
      PYTHONPATH=/tmp/base python bench/dump_transitions.py default fine wide --out /tmp/old
      python bench/dump_transitions.py --compare /tmp/old /tmp/new
      python bench/dump_transitions.py fine --show OBS:ACTION [OBS:ACTION ...]
      python bench/dump_transitions.py fine --explain /tmp/old /tmp/new

A breadth-first search from every start of every layout (the scene's start and,
for scenes with exploring starts, every start position) steps every action of
every reachable non-terminal state through ``SceneModel.step`` with the cache off
(one model, so every transition runs the physics once, in the search's order).
Each transition is written as ``obs action digest``, the digest a hash of every
field of the ``Transition`` (state, reward, rule, path, object, bin, obs, info)
with each float in its exact hex form (``transition_bits`` of the property tests). ``--compare`` names the transitions whose
digests differ; ``--show`` prints them in full on the code it runs on; ``--explain``
sorts the differing transitions of a scene into kinds by what the move was and
what it does now on the code it runs on (for issue 19: every one a vertical
press onto the standing object from its top, which now topples it where it stood).

Scenes: ``default``, or a scene file's stem under scenes/ (``fine``, ``wide``),
or a path to a TOML file.
"""

from __future__ import annotations

import argparse
import gzip
import hashlib
import sys
import time
from collections import deque
from pathlib import Path
from typing import Any, Iterator, Sequence

from uarm_tui.sim.config import SceneConfig
from uarm_tui.sim.factory import load_scene
from uarm_tui.sim.env import PickPlaceEnv

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "scenes"
sys.path.insert(0, str(ROOT / "tests"))
from test_sim_properties import transition_bits  # noqa: E402  (every field, floats in exact hex)


def scene_named(name: str) -> SceneConfig:
    if name == "default":
        return SceneConfig()
    path = Path(name) if name.endswith(".toml") else SCENES / f"{name}.toml"
    return load_scene(path)


def transitions(scene: SceneConfig, detect: str | None = None) -> Iterator[tuple[int, int, Any]]:
    """(obs, action, transition) for every reachable non-terminal state and action."""
    env = PickPlaceEnv(scene, cache=False)
    model = env.model
    if detect is not None:  # the simulator's other contact detection
        from uarm_tui.sim.physics import World

        model.world = World(scene, detect=detect)
    starts = []
    for k in range(len(env.layouts)):
        base = model.start_state_of(k)
        starts.append(base)
        for where in env.start_positions:
            starts.append(base._replace(gripper=env.lattice.cell(*where)))
    seen = set(starts)
    queue = deque(dict.fromkeys(starts))
    while queue:
        s = queue.popleft()
        obs = model.codec.encode(s)
        for a in range(model.n_actions):
            t = model.step(s, a)
            yield obs, a, t
            if not t.terminated and t.state not in seen:
                seen.add(t.state)
                queue.append(t.state)


def dump(name: str, out: Path, detect: str | None) -> None:
    t0 = time.perf_counter()
    n = 0
    with gzip.open(out / f"{name}.txt.gz", "wt") as f:
        for obs, a, t in transitions(scene_named(name), detect):
            digest = hashlib.blake2b(repr(transition_bits(t)).encode(), digest_size=8).hexdigest()
            f.write(f"{obs} {a} {digest}\n")
            n += 1
    print(f"{name}: {n:,} transitions in {time.perf_counter() - t0:.1f} s -> {out / f'{name}.txt.gz'}")


def read(path: Path) -> dict[tuple[int, int], str]:
    with gzip.open(path, "rt") as f:
        return {(int(o), int(a)): d for o, a, d in (line.split() for line in f)}


def compare(old: Path, new: Path) -> int:
    differ = 0
    for path in sorted(old.glob("*.txt.gz")):
        a, b = read(path), read(new / path.name)
        changed = sorted(k for k in a.keys() & b.keys() if a[k] != b[k])
        only = len(a.keys() ^ b.keys())
        differ += len(changed) + only
        print(f"{path.name}: {len(a):,} vs {len(b):,} transitions; {len(changed):,} differ; {only:,} in one only")
        for obs, act in changed[:50]:
            print(f"  {obs}:{act}")
    return 1 if differ else 0


def show(name: str, keys: Sequence[str], detect: str | None = None) -> None:
    """Each transition as the search reaches it (the same history as in the dump)."""
    want = {tuple(int(v) for v in k.split(":")) for k in keys}
    env = PickPlaceEnv(scene_named(name), cache=False)
    for obs, a, t in transitions(scene_named(name), detect):
        if (obs, a) in want:
            print(f"{obs}:{a} from {env.model.codec.describe(env.model.codec.decode(obs))} "
                  f"{env.action_label(a)}: rule {t.rule.name}, object {t.object}, bin {t.bin}, "
                  f"path {t.path[:2]}...{t.path[-1:]}")
            want.discard((obs, a))
            if not want:
                return


def explain(name: str, old: Path, new: Path) -> None:
    """Count the differing transitions of ``name`` by kind (see the module docstring)."""
    import collections
    import math

    from uarm_tui.sim.interface import Place

    a, b = read(old / f"{name}.txt.gz"), read(new / f"{name}.txt.gz")
    model = PickPlaceEnv(scene_named(name), cache=False).model
    lat, scene = model.lattice, model.scene
    kinds: collections.Counter = collections.Counter()
    for obs, act in sorted(k for k in a if a[k] != b.get(k)):
        s = model.codec.decode(obs)
        x, y, z = lat.cell_point(s.gripper)
        tx, ty, tz = lat.cell_point(lat.move_target(s.gripper, act)) if lat.is_move(act) else (x, y, z)
        standing = s.place == Place.STANDING
        ox, oy = lat.xy_point(s.slot) if standing else (math.nan, math.nan)
        t = model.step(s, act)
        kinds[(
            "vertical press from the object's top" if standing and abs(tx - x) < 1e-9 and abs(ty - y) < 1e-9
            and tz < z and abs(z - scene.object.height) < 1e-9
            and math.hypot(x - ox, y - oy) < scene.gripper.radius + scene.object.radius else "other",
            "closed" if s.engaged else "open",
            t.rule.name,
            "object where it stood" if t.object is not None and math.hypot(t.object[0] - ox, t.object[1] - oy) < 1e-9
            else "object moved",
        )] += 1
    print(f"{name}: {sum(kinds.values()):,} transitions differ")
    for kind, count in kinds.most_common():
        print(f"  {count:>8,}  " + ", ".join(kind))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=["default", "fine", "wide"])
    parser.add_argument("--out", type=Path, default=Path("transitions"))
    parser.add_argument("--compare", nargs=2, type=Path, metavar=("OLD", "NEW"))
    parser.add_argument("--show", nargs="+", metavar="OBS:ACTION")
    parser.add_argument("--explain", nargs=2, type=Path, metavar=("OLD", "NEW"))
    parser.add_argument("--detect", choices=("swept", "stepped"), default=None,
                        help="the contact detection (default: the simulator's own; older versions have no choice)")
    args = parser.parse_args(argv)
    if args.compare:
        return compare(*args.compare)
    if args.explain:
        for name in args.scenes:
            explain(name, *args.explain)
        return 0
    if args.show:
        show(args.scenes[0], args.show, args.detect)
        return 0
    args.out.mkdir(parents=True, exist_ok=True)
    import uarm_tui

    print(f"simulator: {Path(uarm_tui.__file__).parent}")
    for name in args.scenes:
        dump(name, args.out, args.detect)
    return 0


if __name__ == "__main__":
    sys.exit(main())
