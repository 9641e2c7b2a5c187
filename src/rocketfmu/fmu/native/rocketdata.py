"""A rocket as the native FMU reads it: one binary resource file per rocket (``*.rkd``), the
block :mod:`rocketfmu.core.blob` writes (its C reader: core/native/rkdata.c)."""

from __future__ import annotations

from ...core.blob import LAYOUT, encode

def encode_config(cfg, name: str | None = None) -> bytes:
    """The resource file of a rocket configuration (rocketfmu.rocket.RocketConfig), flown as the
    Python FMU flies it with its default parameters."""
    from ...rocket import build_model

    model = build_model(cfg.with_environment(deflection=False))
    return encode(model, angle_deg=cfg.angle_deg, heading_deg=cfg.heading_deg, rod_radius_m=cfg.rod_radius_m,
                  rod_modulus_pa=cfg.rod_modulus_pa, name=name or cfg.name)


__all__ = ["encode", "encode_config", "LAYOUT"]
