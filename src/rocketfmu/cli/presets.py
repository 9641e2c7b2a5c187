"""``rocketfmu presets``: list the shipped rockets with a one-line description."""

from __future__ import annotations

from ..rocket import load_preset, preset_names


def add_parser(sub) -> None:
    p = sub.add_parser("presets", help="list the shipped rockets", description="List the shipped rockets.")
    p.set_defaults(func=run)


def run(args) -> int:
    names = preset_names()
    width = max(len(n) for n in names)
    for name in names:
        print(f"{name:<{width}}  {load_preset(name).description}")
    return 0
