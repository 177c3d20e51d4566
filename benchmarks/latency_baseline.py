"""Success and e_mean (kinematic world) or time to reach (camera world) of trained models against the controller's
sensor delay: the baseline a predictive controller is measured against (docs/adaptation.md, Sensor latency).

Each model runs its own world's servo protocol exactly as ``dmsnn servo MODEL --seed S --sensor-delay-ms D
[--targets N] [--repeats R]`` does, in one process (the network compiled once), and the table is printed as
Markdown; ``--json OUT`` keeps every summary.

    python benchmarks/latency_baseline.py sep.npz conj.npz --seeds 100,200 --delays 0,33,66,100 [--repeats 1]
    python benchmarks/latency_baseline.py ur5e.npz --targets 5 --dataset ur5e.babbling.npz
    python benchmarks/latency_baseline.py ur5e.npz --oracle   # the camera world's held-out protocol: true marker
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from dmsnn.config import load_config
from dmsnn.modelio import load_model
from dmsnn.outputs import write_json
from dmsnn.worlds import ServoRequest, make_world
from dmsnn.worlds.camera import make_scene
from dmsnn.worlds.camera.heldout import oracle_servo


def run(
    path: str, seed: int, delay_ms: float, targets: int | None, repeats: int | None, dataset: str | None
) -> dict[str, Any]:
    """The summary ``dmsnn servo`` writes for ``path`` at this seed and delay (``dataset``: a camera model's
    babbling run, if not beside it)."""
    model = load_model(path)
    world = make_world(model.settings.to_dict())
    protocol = model.settings.get(world.protocol_section)
    request = ServoRequest(
        targets=protocol["targets"] if targets is None else targets,
        seed=seed,
        repeats=(protocol["repeats"] if repeats is None else repeats) if "repeats" in protocol else None,
        dataset=dataset,
        loop={"sensor_delay_ms": delay_ms},
    )
    return {**world.servo(model, path, request, log=lambda _: None), "layout": model.layout.name}


def run_oracle(path: str, seed: int, delay_ms: float, targets: int | None) -> dict[str, Any]:
    """A camera model's held-out protocol (the marker's true position, no rendering; targets rendered once) at this
    seed and delay: :func:`~dmsnn.worlds.camera.heldout.oracle_servo`."""
    model = load_model(path)
    sets = [f"visual_servo.seed={seed}", f"servo.sensor_delay_ms={delay_ms}"]
    cfg = load_config(model.settings.to_dict(), sets + ([] if targets is None else [f"visual_servo.targets={targets}"]))
    scene = make_scene(cfg)
    try:
        return {**oracle_servo(cfg, scene, model), "layout": model.layout.name}
    finally:
        scene.close()


def row(path: str, seed: int, delay_ms: float, s: dict[str, Any]) -> str:
    ok = f"{s['success_rate']:.0%} of {s.get('n_trials', s['n_targets'])}"
    if "e_mean_mm" in s:
        return f"| {Path(path).stem} | {s['layout']} | {seed} | {delay_ms:g} | {ok} | {s['e_mean_mm']:.2f} mm |"
    return f"| {Path(path).stem} | {s['layout']} | {seed} | {delay_ms:g} | {ok} | {s['median_time_to_reach_s']:.2f} s |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("models", nargs="+", help="model files written by dmsnn train")
    parser.add_argument("--seeds", default="100,200", help="servo seeds")
    parser.add_argument("--delays", default="0,33,66,100", help="sensor delays (ms)")
    parser.add_argument("--targets", type=int, help="targets (default: each model's protocol)")
    parser.add_argument("--repeats", type=int, help="repeats, kinematic world (default: the model's protocol)")
    parser.add_argument("--dataset", help="camera models: the babbling run (default: the one beside the model)")
    parser.add_argument(
        "--oracle", action="store_true", help="camera models: the held-out protocol (true marker, no rendering)"
    )
    parser.add_argument("--json", help="write every summary here")
    args = parser.parse_args()
    out: list[dict[str, Any]] = []
    print("| model | layout | servo seed | delay ms | success | e_mean (kinematic) / median time to reach (camera) |")
    print("|---|---|---|---|---|---|")
    for path in args.models:
        for seed in (int(s) for s in args.seeds.split(",")):
            for delay in (float(d) for d in args.delays.split(",")):
                if args.oracle:
                    s = run_oracle(path, seed, delay, args.targets)
                else:
                    s = run(path, seed, delay, args.targets, args.repeats, args.dataset)
                print(row(path, seed, delay, s), flush=True)
                out.append({"model": path, "seed": seed, "delay_ms": delay, **s})
    if args.json:
        write_json(args.json, json.loads(json.dumps(out, default=float)))


if __name__ == "__main__":
    main()
