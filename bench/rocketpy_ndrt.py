"""NDRT 2020 in rocketpy 1.13's 3-DOF point-mass mode with its ERA5 weather (the bench's peer).

Same inputs as the project's preset (ndrt-2020): 18.998 kg + the motor's 1.848 kg casing,
Cd 0.44 on a 0.203 m body, Cesaroni L1395, rail 3.353 m at 90 deg, heading 181 deg; drogue
CdS 0.4378 m2 at apogee + 1 s, main 16.05 m2 at 167.64 m AGL + 1 s.
"""

from __future__ import annotations

import datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NDRT = ROOT / "flightlogs" / "ndrt_2020"


def build(parachutes: bool = True, weather: bool = True):
    from rocketpy import Environment, Flight, PointMassMotor, PointMassRocket

    env = Environment(latitude=41.775447, longitude=-86.572467, elevation=206,
                      date=datetime.datetime(2020, 2, 23, 16))
    if weather:
        env.set_atmospheric_model(type="Reanalysis", file=str(NDRT / "ndrt_2020_weather_data_ERA5.nc"),
                                  dictionary="ECMWF")
    motor = PointMassMotor(thrust_source=str(NDRT / "Cesaroni_4895L1395-P.eng"), dry_mass=1.848,
                           propellant_initial_mass=2.475)
    rocket = PointMassRocket(radius=0.203 / 2, mass=18.998, center_of_mass_without_motor=0,
                             power_off_drag=0.44, power_on_drag=0.44)
    rocket.add_motor(motor, position=0)
    if parachutes:
        rocket.add_parachute("Drogue", cd_s=0.4378, trigger="apogee", lag=1)
        rocket.add_parachute("Main", cd_s=16.05, trigger=167.64, lag=1)
    return lambda: Flight(rocket=rocket, environment=env, rail_length=3.353, inclination=90, heading=181,
                          terminate_on_apogee=False, simulation_mode="3 DOF")


if __name__ == "__main__":
    import time

    for chutes in (False, True):
        fly = build(chutes)
        t0 = time.perf_counter()
        f = fly()
        dt = time.perf_counter() - t0
        print(f"parachutes={chutes}: apogee {f.apogee - f.env.elevation:.2f} m AGL at {f.apogee_time:.2f} s, "
              f"impact {f.x_impact:.1f} m E {f.y_impact:.1f} m N at {f.t_final:.2f} s ({dt:.2f} s)")
        for e in f.parachute_events:
            print("   ", e[0], e[1].name)
