"""``tssw bench NAME``: the measurements, each a module ``tssw.bench.NAME``.

Each bench module defines ``add_arguments(parser)`` and ``run(args) -> dict``; the dict is
also written as JSON (``--json``, default ``out/bench/NAME.json``) for the editor's plots.
"""

from __future__ import annotations

import importlib
import json
import pathlib
import pkgutil

import numpy as np


def _bench_modules():
    import tssw.bench as pkg

    return sorted(m.name for m in pkgutil.iter_modules(pkg.__path__) if not m.name.startswith("_"))


def register(subparsers) -> None:
    parser = subparsers.add_parser("bench", help="run a measurement and print its tables")
    sub = parser.add_subparsers(dest="bench", metavar="NAME")
    for name in _bench_modules():
        module = importlib.import_module(f"tssw.bench.{name}")
        doc = (module.__doc__ or name).strip().splitlines()[0]
        p = sub.add_parser(name, help=doc, description=doc)
        p.add_argument("--json", type=pathlib.Path, default=None, help="where to write results")
        p.add_argument(
            "-y", "--overwrite", action="store_true", help="replace an existing --json file"
        )
        module.add_arguments(p)
        p.set_defaults(func=_run, bench_module=module, bench_name=name)
    parser.set_defaults(func=lambda args: parser.print_help() or 2)


def _run(args) -> int:
    from tssw.outputs import check_output, write_text

    for name in ("frames", "fetches", "runs", "repeats"):
        value = getattr(args, name, None)
        if isinstance(value, int) and value < 1:
            raise ValueError(f"--{name} must be at least 1, got {value}")

    # The default file is the bench's own (re-written each run); a named one is the user's.
    path = args.json or pathlib.Path("out") / "bench" / f"{args.bench_name}.json"
    overwrite = args.json is None or args.overwrite
    check_output(path, "json", overwrite=overwrite)  # before minutes of measuring
    result = args.bench_module.run(args)
    write_text(path, json.dumps(result, indent=1, default=_jsonable), "json", overwrite=overwrite)
    print(f"\nresults written to {path}")
    return 0


def _jsonable(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")
