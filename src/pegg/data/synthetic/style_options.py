"""``pegg-synth`` flags of realistic scenes (:class:`pegg.world.SceneStyle`): the sensor models,
fields of view, table styles, bins, shiny objects and colour jitter, and how a preset's
``views`` and ``style`` become the flags' defaults."""

from __future__ import annotations

import argparse
from dataclasses import replace
from typing import TYPE_CHECKING

from pegg.world.options import SENSOR_NAMES, TABLE_STYLES

if TYPE_CHECKING:
    from pegg.world.style import SceneStyle

__all__ = ["add_style_arguments", "preset_defaults", "style_from_arguments"]

_STYLE_FLAGS = {  # flag destination -> SceneStyle field
    "sensor": "sensors",
    "fov": "fov_y_deg",
    "table_style": "tables",
    "bin": "bin_probability",
    "shiny": "shiny_probability",
    "colour_jitter": "colour_jitter",
}


def _names(choices: tuple[str, ...]):
    def parse(text: str) -> tuple[str, ...]:
        names = tuple(n.strip() for n in text.split(",") if n.strip())
        unknown = [n for n in names if n not in choices]
        if unknown or not names:
            raise argparse.ArgumentTypeError(
                f"expected a comma-separated list of {', '.join(choices)}; got {text!r}"
            )
        return names

    return parse


def _range(text: str) -> tuple[float, float]:
    """``"45"`` -> ``(45.0, 45.0)``, ``"35-55"`` -> ``(35.0, 55.0)``."""
    try:
        lo, _, hi = text.partition("-")
        return float(lo), float(hi or lo)
    except ValueError as err:
        raise argparse.ArgumentTypeError(
            f"expected a value V or a range MIN-MAX; got {text!r}"
        ) from err


def add_style_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the realistic-scene flags; any of them makes the scenes styled (the others keep
    :class:`SceneStyle`'s defaults or the preset's)."""
    group = parser.add_argument_group("realistic scenes (any of these styles the scenes)")
    group.add_argument(
        "--sensor",
        type=_names(SENSOR_NAMES),
        metavar="NAME[,NAME...]",
        help=f"depth sensor models, one per scene: {', '.join(SENSOR_NAMES)}",
    )
    group.add_argument(
        "--fov", type=_range, metavar="DEG|MIN-MAX", help="vertical field of view, degrees 20-90"
    )
    group.add_argument(
        "--table-style",
        type=_names(TABLE_STYLES),
        metavar="NAME[,NAME...]",
        help=f"table styles, one per scene: {', '.join(TABLE_STYLES)}",
    )
    group.add_argument("--bin", type=float, metavar="P", help="odds of a walled bin (0-1)")
    group.add_argument("--shiny", type=float, metavar="P", help="odds of a shiny object (0-1)")
    group.add_argument("--colour-jitter", type=float, metavar="S", help="colour jitter (0-1)")


def preset_defaults(preset: dict) -> dict:
    """A preset's settings as ``pegg-synth`` defaults: its ``views`` become ``camera_heights``
    and ``tilt``, its ``style`` the realistic-scene flags; the rest is kept."""
    defaults = dict(preset)
    views = defaults.pop("views", None)
    if views is not None:
        defaults.update(camera_heights=views.heights_m, tilt=views.max_tilt_deg)
    style = defaults.pop("style", None)
    if style is not None:
        defaults.update({flag: getattr(style, field) for flag, field in _STYLE_FLAGS.items()})
    return defaults


def style_from_arguments(args: argparse.Namespace) -> SceneStyle | None:
    """The scene style the flags ask for (``None``: no flag given and no preset style)."""
    from pegg.world.style import SceneStyle

    given = {f: getattr(args, d) for d, f in _STYLE_FLAGS.items() if getattr(args, d) is not None}
    return replace(SceneStyle(), **given) if given else None
