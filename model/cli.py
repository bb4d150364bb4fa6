"""``agv-model``: train, evaluate and query the docking-distance network.

    agv-model train data/sweep -o runs/model
    agv-model evaluate runs/model data/sweep -o reports/sweep
    agv-model predict runs/model --distance-from-wall 420 --rotation-angle 0.1 \\
        --distance-setpoint 500 --base-speed 2.5 [--wall L --front-setpoint 250] [--json]
    agv-model noise-floor -o noise_floor.json [--conditions 200 --repeats 10]

A known error is one ``agv-model: error: ...`` line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Dict, List, Optional

from model.config import ACTIVATIONS, SCHEDULES, TrainConfig
from model.errors import ModelError
from model.noise_floor import NoiseFloorConfig
from nodes.common.cli import OneLineParser, guarded, positive, seed
from nodes.common.errors import ConfigError
from nodes.common.names import CONTROLLERS, WALL_CHOICES, WALL_TYPES
from nodes.control.docking import SafetyConfig


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="agv-model", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    cmd = sub.add_parser("train", help="train on a dataset folder (agv-dataset build)")
    cmd.add_argument("data", type=Path, help="dataset folder")
    cmd.add_argument("-o", "--out", type=Path, required=True, help="model folder to write")
    t = TrainConfig().trainer
    shape = TrainConfig().network
    cmd.add_argument(
        "--seed", type=seed, default=t.seed, help=f"split and initialisation seed ({t.seed})"
    )
    cmd.add_argument(
        "--epochs", type=positive, default=t.max_epochs, help=f"maximum epochs ({t.max_epochs})"
    )
    cmd.add_argument(
        "--schedule",
        choices=SCHEDULES,
        default=t.schedule,
        help=f"learning rate: one cycle over all epochs, or constant with early stopping "
        f"({t.schedule})",
    )
    cmd.add_argument(
        "--patience",
        type=positive,
        default=t.patience,
        help=f"early stopping, constant schedule only ({t.patience})",
    )
    cmd.add_argument(
        "--activation",
        choices=ACTIVATIONS,
        default=shape.activation,
        help=f"hidden layers' activation ({shape.activation})",
    )
    cmd.add_argument(
        "--hidden",
        type=positive,
        nargs="+",
        default=list(shape.hidden),
        help=f"hidden widths ({' '.join(map(str, shape.hidden))})",
    )
    cmd.add_argument(
        "--batch-size", type=positive, default=t.batch_size, help=f"batch size ({t.batch_size})"
    )
    cmd.add_argument(
        "--learning-rate",
        type=float,
        default=t.learning_rate,
        help=f"Adam learning rate, the cycle's peak ({t.learning_rate:g})",
    )
    cmd.add_argument("--force", action="store_true", help="replace an existing model folder")
    cmd.add_argument("--quiet", action="store_true", help="no per-epoch lines")
    cmd = sub.add_parser("evaluate", help="metrics, baselines, noise floor, figures, report.md")
    cmd.add_argument("model", type=Path, help="model folder (agv-model train)")
    cmd.add_argument("data", type=Path, help="dataset folder")
    cmd.add_argument("-o", "--out", type=Path, required=True, help="report folder to write")
    cmd.add_argument(
        "--noise-floor", type=Path, help="JSON from agv-model noise-floor (else computed)"
    )
    _floor_arguments(cmd, with_seed=False)
    cmd.add_argument("--title", default="", help="report title")
    cmd.add_argument("--force", action="store_true", help="replace an existing report folder")
    cmd = sub.add_parser("predict", help="predicted docking distance with its 90 %% interval")
    cmd.add_argument("model", type=Path, help="model folder or its model.ts")
    cmd.add_argument("--distance-from-wall", type=float, required=True, metavar="MM")
    cmd.add_argument("--rotation-angle", type=float, required=True, metavar="RAD")
    cmd.add_argument("--distance-setpoint", type=float, required=True, metavar="MM")
    cmd.add_argument("--base-speed", type=float, required=True, metavar="RAD_S")
    cmd.add_argument("--wall", choices=WALL_TYPES, default="straight")
    cmd.add_argument(
        "--front-setpoint", type=float, default=250.0, metavar="MM", help="L only (250)"
    )
    cmd.add_argument(
        "--initial-front-distance",
        type=float,
        metavar="MM",
        help="the forward sensors' reading at the start (default: none, as on a straight wall "
        "with nothing ahead)",
    )
    cmd.add_argument("--json", action="store_true", help="print one JSON object")
    cmd = sub.add_parser("noise-floor", help="estimate the noise floor with the headless simulator")
    cmd.add_argument("-o", "--out", type=Path, required=True, help="JSON file to write")
    cmd.add_argument("--force", action="store_true", help="replace an existing JSON file")
    _floor_arguments(cmd, with_seed=True)
    cmd.add_argument("--wall", choices=WALL_CHOICES, default="both")
    cmd.add_argument(
        "--controller",
        choices=CONTROLLERS,
        nargs="+",
        default=["default"],
        help="preset(s): several run on the same conditions and noise seeds and print side by "
        "side (default: default)",
    )
    which = cmd.add_mutually_exclusive_group()
    which.add_argument(
        "--config", type=Path, help="YAML overrides of config/agv.yaml (default: the defaults)"
    )
    which.add_argument(
        "--data", type=Path, help="a dataset folder: use the config its trials ran with"
    )
    return parser


def _floor_arguments(cmd: argparse.ArgumentParser, with_seed: bool) -> None:
    f = NoiseFloorConfig()
    cmd.add_argument(
        "--conditions", type=positive, default=f.conditions, help=f"conditions ({f.conditions})"
    )
    cmd.add_argument(
        "--repeats", type=positive, default=f.repeats, help=f"noise seeds each ({f.repeats})"
    )
    if with_seed:
        cmd.add_argument("--seed", type=seed, default=f.seed, help=f"seed ({f.seed})")


def _floor(args: argparse.Namespace) -> NoiseFloorConfig:
    seed = getattr(args, "seed", NoiseFloorConfig().seed)
    return NoiseFloorConfig(args.conditions, args.repeats, seed)


def _log(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def run_train(args: argparse.Namespace, argv: List[str]) -> int:
    from model.fit import fit_model

    config = TrainConfig.of(
        hidden=tuple(args.hidden),
        learning_rate=args.learning_rate,
        batch_size=args.batch_size,
        max_epochs=args.epochs,
        patience=args.patience,
        schedule=args.schedule,
        activation=args.activation,
        seed=args.seed,
    )
    log = None if args.quiet else _log
    meta = fit_model(args.data, args.out, config, ["agv-model", *argv], args.force, log)
    metrics = meta["metrics"]
    summary = ", ".join(f"{w} val MAE {m['val']['mae_mm']:.2f} mm" for w, m in metrics.items())
    print(f"wrote {args.out} in {meta['train_seconds']:.1f} s: {summary}")
    return 0


def run_evaluate(args: argparse.Namespace) -> int:
    from model.evaluate import EvalConfig, write_evaluation

    config = EvalConfig(args.model, args.data, args.out, args.noise_floor, _floor(args), args.title)
    result = write_evaluation(config, args.force, log=_log)
    for wall, row in result["comparison"].items():
        floor = row.get("mae_over_noise_floor")
        floor_text = "" if floor is None else f", {floor:.2f} x noise floor"
        print(
            f"{wall}: MAE {row['network_mae_mm']:.2f} mm{floor_text}, "
            f"{row['mae_over_best_baseline']:.2f} x {row['best_baseline']}, "
            f"coverage {100 * row['interval_coverage']:.1f} %"
        )
    print(f"wrote {args.out / 'report.md'}")
    return 0


# What a prediction's inputs may be (units in the names of the features): a start the
# robot can be at, a goal it can dock to (nodes.control.docking.SafetyConfig's limits).
_SAFE = SafetyConfig()
INPUT_RANGES = {
    "distance_from_wall": (0.0, 20000.0),
    "rotation_angle": (-1.0, 1.0),
    "distance_setpoint": (_SAFE.min_distance_setpoint_mm, 20000.0),
    "base_speed": (0.0, _SAFE.max_base_speed_rad_s),
    "front_setpoint": (0.0, 20000.0),
    "initial_front_distance": (0.0, 20000.0),
}


def check_inputs(values: Dict[str, float]) -> None:
    """Refuse a non-finite or out-of-range input, naming it and its range."""
    for name, value in values.items():
        low, high = INPUT_RANGES[name]
        strict = low == 0.0  # a distance or a speed: above 0
        inside = low < value <= high if strict else low <= value <= high
        if not (math.isfinite(value) and inside):
            flag = "--" + name.replace("_", "-")
            span = f"({low:g}, {high:g}]" if strict else f"[{low:g}, {high:g}]"
            raise ModelError(f"{flag}: must be a finite number in {span}, got {value!r}")


def run_predict(args: argparse.Namespace) -> int:
    from model.predictor import Predictor, PredictorError

    path = args.model / "model.ts" if args.model.is_dir() else args.model
    if not path.is_file():
        raise ModelError(f"{args.model}: no TorchScript model (model.ts) there")
    values = {
        "distance_from_wall": args.distance_from_wall,
        "rotation_angle": args.rotation_angle,
        "distance_setpoint": args.distance_setpoint,
        "base_speed": args.base_speed,
        "front_setpoint": args.front_setpoint,
    }
    if args.initial_front_distance is not None:
        values["initial_front_distance"] = args.initial_front_distance
    try:
        check_inputs(values)
        low, median, high = Predictor(str(path)).predict(args.wall, values)
        if not all(math.isfinite(v) for v in (low, median, high)):
            raise ModelError("the model gave a non-finite docking distance for these inputs")
    except (PredictorError, ModelError) as err:
        if args.json:  # a caller parsing --json gets JSON, also for a refusal
            print(json.dumps({"error": str(err)}))
        raise ModelError(str(err)) from err
    if args.json:
        print(
            json.dumps(
                {
                    "docking_distance_mm": median,
                    "low_mm": low,
                    "high_mm": high,
                    "interval": 0.9,
                    "wall": args.wall,
                }
            )
        )
    else:
        print(f"docking distance {median:.0f} mm (90 % interval {low:.0f} - {high:.0f} mm)")
    return 0


def run_noise_floor(args: argparse.Namespace) -> int:
    from model.evaluate import read_run_config
    from model.noise_floor import side_by_side, write_noise_floor
    from nodes.common.outputs import refuse_existing
    from nodes.sim.settings import load_config

    refuse_existing(args.out, args.force)
    walls = WALL_TYPES if args.wall == "both" else (args.wall,)
    config = read_run_config(args.data) if args.data else load_config(args.config)
    presets = list(dict.fromkeys(args.controller))  # each once, in the order given
    result = write_noise_floor(args.out, walls, _floor(args), presets, config)
    print(side_by_side(result, walls))
    return 0


def main(argv: Optional[List[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    handlers = {
        "train": lambda: run_train(args, argv),
        "evaluate": lambda: run_evaluate(args),
        "predict": lambda: run_predict(args),
        "noise-floor": lambda: run_noise_floor(args),
    }
    return guarded("agv-model", handlers[args.command], (ModelError, ConfigError))


def entry() -> None:
    sys.exit(main())


if __name__ == "__main__":
    entry()
