"""The look options shared by ``tssw render`` and ``tssw batch``: ``--preset`` and the mode
options (``--mode expression --c 1.3 ...``, ``--method``, ``--alpha``, ``--beta``).

Options given on the command line override the preset's; options left out take the
preset's value, else the mode's (or the engine's) default, so a preset without a method
renders with the engine's default method.
"""

from __future__ import annotations

from tssw.modes import MODE_NAMES
from tssw.modes.shape import CONTROLS
from tssw.pipeline import METHODS

SHAPE_FLAGS = tuple((f"shape_{name}", name) for name, _, _ in CONTROLS)

# (flag destination, mode parameter) of each mode
MODE_FLAGS = {
    "expression": (("c", "c"), ("neutral", "neutral")),
    "beauty": (("strength", "strength"), ("sex", "sex"), ("neutral", "neutral"),
               ("training_set", "training_set")),
    "shape": SHAPE_FLAGS,
    "makeup": (("template", "template"), ("detail", "detail"), ("colour", "colour"),
               ("smooth", "smooth"), ("skin_tone", "skin_tone"), ("lip_colour", "lips"),
               ("eye_shadow", "eye_shadow"), ("cheeks", "cheeks"),
               ("template_face", "template_face")),
    "replacement": (("source", "source"), ("offset", "offset")),
}  # fmt: skip


def add_look_arguments(p) -> None:
    """Add ``--preset``, ``--mode`` and the mode and warper options to parser ``p``."""
    p.add_argument("--preset", help="preset JSON (mode, parameters, method, alpha, beta); "
                   "options given here override it")  # fmt: skip
    p.add_argument("--mode", choices=MODE_NAMES, help="editing mode (or from --preset)")
    p.add_argument("--c", type=float, help="expression factor in (0, 3] (1.3)")
    p.add_argument("--neutral", type=int, help="neutral frame (expression, beauty)")
    p.add_argument("--strength", type=float, help="beauty strength in [0, 1] (1)")
    p.add_argument("--sex", choices=("F", "M", "any"), help="beauty subset (F)")
    p.add_argument("--training-set", help="beauty: own shapes .npz (shapes, scores)")
    p.add_argument("--template", help="makeup template photo (omit: skin smoothing only)")
    p.add_argument("--detail", type=float, help="makeup detail weight [0, 1] (0.8)")
    p.add_argument("--colour", type=float, help="makeup colour weight [0, 1] (0.6)")
    p.add_argument("--smooth", type=float, help="skin smoothing [0, 1] (0.7)")
    p.add_argument(
        "--skin-tone",
        type=float,
        help="makeup: share of the template's skin tone on plain skin [0, 1] (0.3)",
    )
    p.add_argument("--lip-colour", type=float, help="makeup: lips weight [0, 1] (1)")
    p.add_argument("--eye-shadow", type=float, help="makeup: lids weight [0, 1] (1)")
    p.add_argument("--cheeks", type=float, help="makeup: cheeks weight [0, 1] (0.8)")
    p.add_argument(
        "--template-face",
        type=int,
        help="makeup: which face of the template photo, 0 = the largest",
    )
    shape = p.add_argument_group(
        "shape controls (--mode shape, or on top of beauty): each in [-1, 1], 0 = unchanged"
    )
    for name, label, plus in CONTROLS:
        shape.add_argument(
            f"--{name.replace('_', '-')}",
            dest=f"shape_{name}",
            type=float,
            metavar="V",
            help=f"{label} (+1: {plus})",
        )
    p.add_argument("--source", help="replacement: the clip whose face is used")
    p.add_argument("--offset", type=int, help="replacement: fixed source offset (no DTW)")
    p.add_argument("--alpha", type=float, help="TSSW smoothness (engine default 0.8)")
    p.add_argument("--beta", type=float, help="TSSW feature weight (engine default)")
    p.add_argument(
        "--method", choices=list(METHODS), metavar="METHOD",
        help="how frames are warped (default: the preset's, else the engine's): "
        + "; ".join(f"{k}: {v}" for k, v in METHODS.items()),
    )  # fmt: skip


def look_from_args(args):
    """The validated look of the parsed options, a :class:`tssw.presets.Preset`
    (PresetError or ValueError, one line)."""
    from tssw import presets  # pydantic: loaded when a command needs it, not for `tssw info`

    base = presets.load(args.preset) if getattr(args, "preset", None) else None
    mode = args.mode or (base.mode if base else None)
    if mode is None:
        raise ValueError("give --mode or --preset")
    params = dict(base.params) if base is not None and base.mode == mode else {}
    for dest, key in MODE_FLAGS[mode]:
        value = getattr(args, dest, None)
        if value is not None:
            params[key] = value
    if mode == "beauty":  # the shape controls on top of beauty's target, as one dict
        shape = dict(params.get("shape") or {})
        for dest, key in SHAPE_FLAGS:
            if getattr(args, dest, None) is not None:
                shape[key] = getattr(args, dest)
        if shape:
            params["shape"] = shape
    if mode == "replacement" and not params.get("source"):
        raise ValueError("--mode replacement needs --source VIDEO")
    doc = {"format": presets.FORMAT, "version": presets.VERSION, "mode": mode, "params": params}
    if base is not None and base.name:
        doc["name"] = base.name
    for key in ("method", "alpha", "beta"):
        value = getattr(args, key, None)
        if value is None and base is not None:
            value = getattr(base, key)
        if value is not None:
            doc[key] = value
    return presets.from_dict(doc, source=None)
