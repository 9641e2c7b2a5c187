"""A rocket as the native FMU reads it: one binary resource file per rocket (``*.rkd``), the
block :mod:`rocketfmu.core.blob` writes (its C reader: core/native/rkdata.c)."""

from __future__ import annotations

from ...core.blob import LAYOUT, encode


def encode_config(cfg, name: str | None = None) -> bytes:
    """The resource file of a rocket configuration (rocketfmu.rocket.RocketConfig), flown as the
    Python FMU flies it with its default parameters: with its attitude (weathercocking; blob v2's
    attitude block) when the rocket file has the data and does not turn it off ([simulation]
    attitude = false), else as the point mass.  Launch-rod deflection is the FMU's parameter: the
    model is built without it, the rod's numbers go along.  A rocket with air brakes carries their
    table (encode_model)."""
    return encode_model(native_model(cfg), cfg, name)


def native_model(cfg):
    """The FlightModel (rocketfmu.core.model) a native FMU embeds of a rocket configuration: built
    without launch-rod deflection (the FMU's parameter)."""
    from ...rocket import build_model

    return build_model(cfg.with_environment(deflection=False))


def encode_model(model, cfg, name: str | None = None) -> bytes:
    """The resource file of native_model(cfg), with cfg's launch settings and rod; a model with air
    brakes (FlightModel.airbrakes) carries their table (core.blob version 3), flown at the FMU's
    input airbrake_level."""
    return encode(model, angle_deg=cfg.angle_deg, heading_deg=cfg.heading_deg, rod_radius_m=cfg.rod_radius_m,
                  rod_modulus_pa=cfg.rod_modulus_pa, name=name or cfg.name)


__all__ = ["encode", "encode_config", "encode_model", "native_model", "LAYOUT"]
