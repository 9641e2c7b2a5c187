"""A rocket as the native FMU reads it: one binary resource file per rocket (``*.rkd``), the
block :mod:`rocketfmu.core.blob` writes (its C reader: core/native/rkdata.c)."""

from __future__ import annotations

from ...core.blob import LAYOUT, encode

#: What a native build says of a rocket with attitude (format with name=).
NATIVE_ATTITUDE_NOTE = ("native FMU: {name} flies as the point mass, without attitude: the native kernel has no "
                        "weathercocking yet, so its ascent drifts downwind (the library and the Python FMU have it)")


def encode_config(cfg, name: str | None = None) -> bytes:
    """The resource file of a rocket configuration (rocketfmu.rocket.RocketConfig), flown as the
    Python FMU flies it with its default parameters, but as the point mass: the native kernel has no
    attitude (weathercocking) yet, so a rocket that has it flies without it here, and the build says
    so (NATIVE_ATTITUDE_NOTE)."""
    from ...rocket import build_model

    model = build_model(cfg.with_environment(deflection=False))
    if model.attitude is not None:
        from ...core.errors import warn

        warn(NATIVE_ATTITUDE_NOTE.format(name=name or cfg.name))
        model = build_model(cfg.with_environment(deflection=False).with_overrides(attitude=False))
    return encode(model, angle_deg=cfg.angle_deg, heading_deg=cfg.heading_deg, rod_radius_m=cfg.rod_radius_m,
                  rod_modulus_pa=cfg.rod_modulus_pa, name=name or cfg.name)


__all__ = ["encode", "encode_config", "LAYOUT", "NATIVE_ATTITUDE_NOTE"]
