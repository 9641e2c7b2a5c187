"""Reference data from rocketpy's 6-DOF flights of NDRT 2020 and EPFL Bella Lui 2020 (issue 23).

For a future weathercocking test: a stable rocket turns into the wind and its ascent drifts upwind.
rocketpy's 6-DOF model integrates the attitude, so its apogee position and ground track show how far
and which way a real rocket weathercocks in its ERA5 wind.

Each flight follows the rocketpy example notebook as published (RocketPy-Team/RocketPy @ NOTEBOOK_COMMIT,
``docs/examples/ndrt_2020_flight_sim.ipynb`` and ``docs/examples/bella_lui_flight_sim.ipynb``): same
Environment (ERA5 file, date, site), Rocket, motor, drag, rail buttons, parachutes (trigger, sampling
rate, lag) and Flight (rail length, inclination, heading). The only deviation is the parachute
trigger noise, set to (0, 0, 0) instead of the notebooks' (0, 8.3, 0.5) Pa, so the flight is
deterministic. The motor and ERA5 files are the copies in ``flightlogs/`` (byte-identical to the
repository's ``data/``, checked by sha256 in ``FILES``).

One more case, ``bella_lui_2020_wind``, is not a notebook's flight: the Bella Lui Rocket and Flight exactly
as above, but in rocketpy's standard atmosphere (ISA pressure and temperature) with a constant wind of
8 m/s from the west (``set_atmospheric_model(type="custom_atmosphere", wind_u=8, wind_v=0)``; same site,
date, elevation 407 m and gravity 9.81 m/s^2). In its ERA5 air Bella Lui lands about 5 m from the pad;
in this wind it drifts far enough east for a test of the landing point's distance and bearing.

Each rocket is also flown with the same Rocket in rocketpy's 3-DOF mode
(``Flight(..., simulation_mode="3 DOF")``): the attitude stays at the rail's (a full ``Rocket`` has
no ``weathercock_coeff``), the surfaces' forces still act on the point mass.

Writes ``tests/data/rocketpy_6dof/{ndrt_2020,bella_lui_2020,bella_lui_2020_wind}.json`` and the ground tracks
``{name}_6dof_track.csv`` and ``{name}_3dof_track.csv`` (time_s, x_east_m, y_north_m, z_agl_m every
0.1 s from ignition, last row at landing). Not run by the tests (it needs rocketpy; each flight takes
about 1 s, the whole script about 10 s on one core). Run from the repository root:

    .venv/bin/python -m pip install 'rocketpy>=1.13'      # the project's ``bench`` extra
    .venv/bin/python bench/rocketpy_6dof_refs.py          # all three cases
    .venv/bin/python bench/rocketpy_6dof_refs.py bella_lui_2020_wind   # only the named case(s)
    .venv/bin/python bench/rocketpy_6dof_refs.py ndrt_2020 --noise   # also the notebook's noisy runs (seeds 1-5)
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "tests" / "data" / "rocketpy_6dof"
NOTEBOOK_REPO = "RocketPy-Team/RocketPy"
NOTEBOOK_COMMIT = "d41dd11efcae7234846b199d9d9b5cdcad17b933"  # HEAD when written; notebooks last changed 59072c5c (2024-11-08)
TRACK_DT_S = 0.1
AOA_MIN_AIRSPEED_M_S = 20.0  # the angle of attack's maximum is also given over the ascent above this airspeed
NOTEBOOK_NOISE_PA = (0, 8.3, 0.5)  # (mean, std, time correlation) of both notebooks' parachutes
NO_NOISE = (0, 0, 0)

# Our copies and the sha256 of the repository's files at NOTEBOOK_COMMIT (they must match).
FILES = {
    "ndrt_2020": {
        "motor": ("flightlogs/ndrt_2020/Cesaroni_4895L1395-P.eng", "data/motors/cesaroni/Cesaroni_4895L1395-P.eng"),
        "weather": ("flightlogs/ndrt_2020/ndrt_2020_weather_data_ERA5.nc", "data/weather/ndrt_2020_weather_data_ERA5.nc"),
    },
    "bella_lui_2020": {
        "motor": ("flightlogs/bella_lui_2020/AeroTech_K828FJ.eng", "data/motors/aerotech/AeroTech_K828FJ.eng"),
        "weather": ("flightlogs/bella_lui_2020/bella_lui_weather_data_ERA5.nc", "data/weather/bella_lui_weather_data_ERA5.nc"),
    },
}
SHA256 = {
    "data/motors/cesaroni/Cesaroni_4895L1395-P.eng": "eb09768c01f3c5f7",
    "data/weather/ndrt_2020_weather_data_ERA5.nc": "e23b2e402bd2b8ed",
    "data/motors/aerotech/AeroTech_K828FJ.eng": "ba778b6add25bb0d",
    "data/weather/bella_lui_weather_data_ERA5.nc": "51a60794fca3a451",
}


def _file(name, kind):
    ours, theirs = FILES[name][kind]
    path = ROOT / ours
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    if not digest.startswith(SHA256[theirs]):
        raise SystemExit(f"{ours}: sha256 {digest[:16]} differs from RocketPy's {theirs} ({SHA256[theirs]})")
    return str(path), {"ours": ours, "rocketpy": theirs, "sha256": digest}


# ---------------------------------------------------------------- NDRT 2020 (notebook cells 4-11)
NDRT = {  # the notebook's `parameters` (nominal values only), SI
    "rocket_mass": 18.998, "motor_structure_mass": 1.848, "burn_time": 3.433, "nozzle_radius": 0.02475,
    "throat_radius": 0.01075, "grain_separation": 0.003, "grain_density": 1519.708,
    "grain_outer_radius": 0.033, "grain_initial_inner_radius": 0.015, "grain_initial_height": 0.12,
    "grains_center_of_mass_position": -0.35, "nozzle_position": 0, "motor_position": 3.391,
    "center_of_mass_without_motor": 1.3, "drag_coefficient": 0.44, "inertia_i": 73.316,
    "inertia_z": 0.15982, "radius": 0.1015, "nose_length": 0.610, "nose_position": 0,
    "fin_span": 0.165, "fin_root_chord": 0.152, "fin_tip_chord": 0.0762, "fin_sweep_angle": 13,
    "fin_position": 3.050, "transition_top_radius": 0.1015, "transition_bottom_radius": 0.0775,
    "transition_length": 0.127, "transition_position": 1.2, "inclination": 90, "heading": 181,
    "rail_length": 3.353,
    "cd_s_drogue": 1.5 * np.pi * (24 * 25.4 / 1000) ** 2 / 4,
    "cd_s_main": 2.2 * np.pi * (120 * 25.4 / 1000) ** 2 / 4,
    "lag_rec": 1,
}


def build_ndrt(noise):
    from rocketpy import Environment, Rocket, SolidMotor

    p = NDRT
    weather, wfile = _file("ndrt_2020", "weather")
    motor_path, mfile = _file("ndrt_2020", "motor")
    env = Environment(gravity=9.81, latitude=41.775447, longitude=-86.572467, date=(2020, 2, 23, 16), elevation=206)
    env.set_atmospheric_model(type="Reanalysis", file=weather, dictionary="ECMWF")
    motor = SolidMotor(
        thrust_source=motor_path, burn_time=p["burn_time"], dry_mass=p["motor_structure_mass"],
        dry_inertia=(0, 0, 0), center_of_dry_mass_position=p["grains_center_of_mass_position"],
        grains_center_of_mass_position=p["grains_center_of_mass_position"], grain_number=5,
        grain_separation=p["grain_separation"], grain_density=p["grain_density"],
        grain_outer_radius=p["grain_outer_radius"], grain_initial_inner_radius=p["grain_initial_inner_radius"],
        grain_initial_height=p["grain_initial_height"], nozzle_radius=p["nozzle_radius"],
        throat_radius=p["throat_radius"], interpolation_method="linear", nozzle_position=p["nozzle_position"],
        coordinate_system_orientation="combustion_chamber_to_nozzle",
    )
    rocket = Rocket(
        radius=p["radius"], mass=p["rocket_mass"], inertia=(p["inertia_i"], p["inertia_i"], p["inertia_z"]),
        power_off_drag=p["drag_coefficient"], power_on_drag=p["drag_coefficient"],
        center_of_mass_without_motor=p["center_of_mass_without_motor"], coordinate_system_orientation="nose_to_tail",
    )
    rocket.set_rail_buttons(1.5, 2, 45)
    rocket.add_motor(motor=motor, position=p["motor_position"])
    rocket.add_nose(length=p["nose_length"], kind="tangent", position=p["nose_position"])
    rocket.add_trapezoidal_fins(
        4, span=p["fin_span"], root_chord=p["fin_root_chord"], tip_chord=p["fin_tip_chord"],
        position=p["fin_position"], sweep_angle=p["fin_sweep_angle"], radius=p["transition_bottom_radius"],
    )
    rocket.add_tail(top_radius=p["transition_top_radius"], bottom_radius=p["transition_bottom_radius"],
                    length=p["transition_length"], position=p["transition_position"])
    rocket.add_parachute("Drogue", cd_s=p["cd_s_drogue"], trigger="apogee", sampling_rate=105, lag=p["lag_rec"], noise=noise)
    rocket.add_parachute("Main", cd_s=p["cd_s_main"], trigger=167.64, sampling_rate=105, lag=p["lag_rec"], noise=noise)
    flight_kw = dict(rail_length=p["rail_length"], inclination=p["inclination"], heading=p["heading"])
    geometry = {
        "coordinate_system": "nose_to_tail: positions are distances aft of the nose tip (m)",
        "body_radius_m": p["radius"],
        "nose": {"kind": "tangent", "length_m": p["nose_length"], "tip_position_m": p["nose_position"],
                 "base_radius_m": p["radius"]},
        "tail_transition": {"note": "a shoulder (reducer) mid-body: the body aft of it has radius 0.0775 m",
                            "top_position_m": p["transition_position"], "length_m": p["transition_length"],
                            "top_radius_m": p["transition_top_radius"], "bottom_radius_m": p["transition_bottom_radius"]},
        "fins": {"count": 4, "shape": "trapezoidal", "root_chord_m": p["fin_root_chord"], "tip_chord_m": p["fin_tip_chord"],
                 "span_m": p["fin_span"], "sweep_angle_deg": p["fin_sweep_angle"], "cant_angle_deg": 0.0,
                 "root_leading_edge_position_m": p["fin_position"], "body_radius_at_fins_m": p["transition_bottom_radius"]},
        "motor": {"nozzle_exit_position_m": p["motor_position"], "designation": "Cesaroni 4895L1395-P",
                  "casing_mass_kg": p["motor_structure_mass"], "burn_time_s": p["burn_time"], "grain_number": 5,
                  "grain_density_kg_m3": p["grain_density"], "grain_outer_radius_m": p["grain_outer_radius"],
                  "grain_initial_inner_radius_m": p["grain_initial_inner_radius"],
                  "grain_initial_height_m": p["grain_initial_height"], "grain_separation_m": p["grain_separation"],
                  "grains_center_of_mass_to_nozzle_m": -p["grains_center_of_mass_position"],
                  "casing_center_of_mass_to_nozzle_m": -p["grains_center_of_mass_position"],
                  "nozzle_radius_m": p["nozzle_radius"], "throat_radius_m": p["throat_radius"]},
        "rail_buttons": {"upper_position_m": 1.5, "lower_position_m": 2.0, "angular_position_deg": 45},
        "mass_without_motor_kg": p["rocket_mass"],
        "center_of_mass_without_motor_position_m": p["center_of_mass_without_motor"],
        "inertia_without_motor_kg_m2": {"I11": p["inertia_i"], "I22": p["inertia_i"], "I33": p["inertia_z"],
                                        "about": "the rocket's center of mass without motor"},
        "drag": {"power_off_cd": p["drag_coefficient"], "power_on_cd": p["drag_coefficient"],
                 "reference_area": "pi * body_radius_m**2"},
        "parachutes": [
            {"name": "Drogue", "cd_s_m2": p["cd_s_drogue"], "trigger": "apogee", "sampling_rate_hz": 105, "lag_s": p["lag_rec"]},
            {"name": "Main", "cd_s_m2": p["cd_s_main"], "trigger_altitude_agl_m": 167.64, "sampling_rate_hz": 105, "lag_s": p["lag_rec"]},
        ],
    }
    setup = {"environment": {"latitude_deg": 41.775447, "longitude_deg": -86.572467, "elevation_m": 206,
                             "date_utc": "2020-02-23T16:00", "gravity_m_s2": 9.81, "atmosphere": "Reanalysis ECMWF",
                             "weather_file": wfile},
             "motor_file": mfile, "rail_length_m": p["rail_length"], "inclination_deg": p["inclination"],
             "heading_deg": p["heading"]}
    return env, rocket, flight_kw, geometry, setup


# ---------------------------------------------------------------- Bella Lui 2020 (notebook cells 4-13)
BELLA = {
    "rocket_mass": 18.227 - 0.001, "burn_time": 2.43, "nozzle_radius": 44.45 / 1000, "throat_radius": 21.4376 / 1000,
    "grain_separation": 3 / 1000, "grain_density": 782.4, "grain_outer_radius": 85.598 / 2000,
    "grain_initial_inner_radius": 33.147 / 1000, "grain_initial_height": 152.4 / 1000, "inertia_i": 0.78267,
    "inertia_z": 0.064244, "radius": 156 / 2000, "distance_rocket_nozzle": -1.1356, "nose_length": 0.242,
    "nose_distance_to_cm": 1.3, "fin_span": 0.200, "fin_root_chord": 0.280, "fin_tip_chord": 0.125,
    "fin_distance_to_cm": -0.75, "tail_top_radius": 156 / 2000, "tail_bottom_radius": 135 / 2000,
    "tail_length": 0.050, "tail_distance_to_cm": -1.0856, "inclination": 89, "heading": 45, "rail_length": 4.2,
    "CdS_drogue": np.pi / 4, "lag_rec": 1,
}
BELLA_WIND_U_V_M_S = (8.0, 0.0)  # bella_lui_2020_wind: constant wind velocity (towards east, towards north), m/s
BELLA_CD = [(0.01, 0.51), (0.02, 0.46), (0.04, 0.43), (0.28, 0.43), (0.29, 0.44), (0.45, 0.44), (0.49, 0.46)]


def build_bella(noise, wind=None):
    """The notebook's Bella Lui; wind=(u_east, v_north) in m/s replaces its ERA5 air by rocketpy's standard
    atmosphere with that constant wind (``custom_atmosphere`` without pressure/temperature: ISA)."""
    from rocketpy import Environment, Function, Rocket, SolidMotor

    p = BELLA
    motor_path, mfile = _file("bella_lui_2020", "motor")
    env = Environment(gravity=9.81, latitude=47.213476, longitude=9.003336, date=(2020, 2, 22, 13), elevation=407)
    if wind is None:
        weather, wfile = _file("bella_lui_2020", "weather")
        env.set_atmospheric_model(type="Reanalysis", file=weather, dictionary="ECMWF")
        atmosphere = {"atmosphere": "Reanalysis ECMWF", "max_expected_height_m": 1000, "weather_file": wfile}
    else:
        env.set_atmospheric_model(type="custom_atmosphere", wind_u=wind[0], wind_v=wind[1])
        atmosphere = {
            "atmosphere": ("rocketpy custom_atmosphere with pressure=None, temperature=None: rocketpy's standard "
                           "atmosphere (Environment.pressure_ISA / temperature_ISA, ISO 2533) at height above sea level"),
            "call": f'Environment.set_atmospheric_model(type="custom_atmosphere", wind_u={wind[0]}, wind_v={wind[1]})',
            "wind_u_east_m_s": wind[0], "wind_v_north_m_s": wind[1],
            "wind_note": ("constant at every height: the air moves towards the east at 8 m/s, i.e. the wind blows "
                          "from the west (rocketpy wind_heading 90 deg, wind_direction 270 deg)"),
            "max_expected_height_m": 1000,
            "coriolis": "on (rocketpy 1.13 default, from latitude_deg)",
            "date_note": "the notebook's; with constant gravity and the standard atmosphere it changes nothing"}
    env.max_expected_height = 1000
    motor = SolidMotor(
        thrust_source=motor_path, burn_time=p["burn_time"], dry_mass=0.001, dry_inertia=(0, 0, 0),
        center_of_dry_mass_position=0.3, grains_center_of_mass_position=0.3, grain_number=3,
        grain_separation=p["grain_separation"], grain_density=p["grain_density"],
        grain_outer_radius=p["grain_outer_radius"], grain_initial_inner_radius=p["grain_initial_inner_radius"],
        grain_initial_height=p["grain_initial_height"], nozzle_radius=p["nozzle_radius"],
        throat_radius=p["throat_radius"], interpolation_method="linear", nozzle_position=0,
        coordinate_system_orientation="nozzle_to_combustion_chamber",
    )
    rocket = Rocket(
        radius=p["radius"], mass=p["rocket_mass"], inertia=(p["inertia_i"], p["inertia_i"], p["inertia_z"]),
        power_off_drag=0.43, power_on_drag=0.43, center_of_mass_without_motor=0,
    )
    rocket.set_rail_buttons(0.1, -0.5)
    rocket.add_motor(motor=motor, position=p["distance_rocket_nozzle"])
    rocket.add_nose(length=p["nose_length"], kind="tangent", position=p["nose_distance_to_cm"] + p["nose_length"])
    rocket.add_trapezoidal_fins(3, span=p["fin_span"], root_chord=p["fin_root_chord"], tip_chord=p["fin_tip_chord"],
                                position=p["fin_distance_to_cm"])
    rocket.add_tail(top_radius=p["tail_top_radius"], bottom_radius=p["tail_bottom_radius"], length=p["tail_length"],
                    position=p["tail_distance_to_cm"])
    rocket.add_parachute("Drogue", cd_s=p["CdS_drogue"], trigger="apogee", sampling_rate=105, lag=p["lag_rec"], noise=noise)
    # The notebook replaces the constant 0.43 by its Cd(Mach) table after adding the parachute, times 1.
    rocket.power_off_drag = Function(BELLA_CD, "Mach Number", "Drag Coefficient with Power Off", "linear", "constant")
    rocket.power_on_drag = Function(BELLA_CD, "Mach Number", "Drag Coefficient with Power On", "linear", "constant")
    rocket.power_off_drag *= 1
    rocket.power_on_drag *= 1
    flight_kw = dict(rail_length=p["rail_length"], inclination=p["inclination"], heading=p["heading"])
    tip = p["nose_distance_to_cm"] + p["nose_length"]  # nose tip in the notebook's tail_to_nose frame (m)
    geometry = {
        "coordinate_system": ("notebook: tail_to_nose with origin at the center of mass without motor (positions "
                              "*_position_m, m, positive towards the nose); *_from_nose_tip_m: the same points as "
                              "distances aft of the nose tip"),
        "body_radius_m": p["radius"],
        "nose": {"kind": "tangent", "length_m": p["nose_length"], "tip_position_m": tip, "tip_from_nose_tip_m": 0.0,
                 "base_radius_m": p["radius"]},
        "tail": {"note": "boattail at the aft end", "top_position_m": p["tail_distance_to_cm"],
                 "top_from_nose_tip_m": tip - p["tail_distance_to_cm"], "length_m": p["tail_length"],
                 "top_radius_m": p["tail_top_radius"], "bottom_radius_m": p["tail_bottom_radius"]},
        "fins": {"count": 3, "shape": "trapezoidal", "root_chord_m": p["fin_root_chord"], "tip_chord_m": p["fin_tip_chord"],
                 "span_m": p["fin_span"], "sweep_angle_deg": None,
                 "sweep_note": "not given: rocketpy's default (TrapezoidalFins sweep_length = root_chord - tip_chord), the tip's leading edge 0.155 m aft of the root's",
                 "cant_angle_deg": 0.0, "root_leading_edge_position_m": p["fin_distance_to_cm"],
                 "root_leading_edge_from_nose_tip_m": tip - p["fin_distance_to_cm"], "body_radius_at_fins_m": p["radius"]},
        "motor": {"nozzle_exit_position_m": p["distance_rocket_nozzle"],
                  "nozzle_exit_from_nose_tip_m": tip - p["distance_rocket_nozzle"], "designation": "AeroTech K828FJ",
                  "casing_mass_kg": 0.001, "burn_time_s": p["burn_time"], "grain_number": 3,
                  "grain_density_kg_m3": p["grain_density"], "grain_outer_radius_m": p["grain_outer_radius"],
                  "grain_initial_inner_radius_m": p["grain_initial_inner_radius"],
                  "grain_initial_height_m": p["grain_initial_height"], "grain_separation_m": p["grain_separation"],
                  "grains_center_of_mass_to_nozzle_m": 0.3, "nozzle_radius_m": p["nozzle_radius"],
                  "throat_radius_m": p["throat_radius"],
                  "note": "the casing's mass is in mass_without_motor_kg (the notebook's motor dry mass is 0.001 kg)"},
        "rail_buttons": {"upper_position_m": 0.1, "lower_position_m": -0.5, "angular_position_deg": 45,
                         "upper_from_nose_tip_m": tip - 0.1, "lower_from_nose_tip_m": tip + 0.5},
        "mass_without_motor_kg": p["rocket_mass"],
        "center_of_mass_without_motor_position_m": 0.0, "center_of_mass_without_motor_from_nose_tip_m": tip,
        "inertia_without_motor_kg_m2": {"I11": p["inertia_i"], "I22": p["inertia_i"], "I33": p["inertia_z"],
                                        "about": "the rocket's center of mass without motor"},
        "drag": {"power_off_cd_mach": BELLA_CD, "power_on_cd_mach": BELLA_CD,
                 "interpolation": "linear, constant beyond the table", "reference_area": "pi * body_radius_m**2"},
        "parachutes": [{"name": "Drogue", "cd_s_m2": p["CdS_drogue"], "trigger": "apogee", "sampling_rate_hz": 105,
                        "lag_s": p["lag_rec"]}],
    }
    setup = {"environment": {"latitude_deg": 47.213476, "longitude_deg": 9.003336, "elevation_m": 407,
                             "date_utc": "2020-02-22T13:00", "gravity_m_s2": 9.81, **atmosphere},
             "motor_file": mfile, "rail_length_m": p["rail_length"], "inclination_deg": p["inclination"],
             "heading_deg": p["heading"]}
    return env, rocket, flight_kw, geometry, setup


def build_bella_wind(noise):
    return build_bella(noise, wind=BELLA_WIND_U_V_M_S)


ROCKETS = {
    "ndrt_2020": (build_ndrt, "docs/examples/ndrt_2020_flight_sim.ipynb"),
    "bella_lui_2020": (build_bella, "docs/examples/bella_lui_flight_sim.ipynb"),
    "bella_lui_2020_wind": (build_bella_wind, "docs/examples/bella_lui_flight_sim.ipynb"),
}
# Cases that are not the notebook's flight: what differs (there is no notebook output to compare them with).
NOT_NOTEBOOK = {
    "bella_lui_2020_wind": ("Environment: rocketpy's standard atmosphere with a constant wind of 8 m/s from the west "
                            "(custom_atmosphere, wind_u = +8 m/s, wind_v = 0) instead of the notebook's ERA5 "
                            "reanalysis; site, date, elevation, gravity, Rocket and Flight as in the notebook"),
}

# What the notebooks print (their stored outputs, with the parachute noise on), for comparison.
NOTEBOOK_OUTPUT = {
    "ndrt_2020": {"apogee_agl_m": 1293.430, "apogee_time_s": 16.650, "apogee_x_east_m": -88.586,
                  "apogee_y_north_m": -204.583, "landing_x_east_m": 416.230, "landing_y_north_m": 134.939,
                  "landing_time_s": 90.112, "out_of_rail_time_s": 0.253, "out_of_rail_speed_m_s": 13.044,
                  "out_of_rail_angle_of_attack_deg": 23.546, "max_speed_m_s": 173.142,
                  "main_ejection_time_s": 59.362, "initial_static_margin_cal": 4.017},
    "bella_lui_2020": {"apogee_agl_m": 460.540, "apogee_time_s": 10.608, "apogee_x_east_m": -9.309,
                       "apogee_y_north_m": -21.286, "landing_x_east_m": -1.328, "landing_y_north_m": -11.114,
                       "landing_time_s": 35.827, "out_of_rail_time_s": 0.359, "out_of_rail_speed_m_s": 16.184,
                       "out_of_rail_angle_of_attack_deg": 4.457, "max_speed_m_s": 86.219,
                       "initial_static_margin_cal": 2.777},
}


def _track(flight, elevation_m):
    t = np.arange(0.0, flight.t_final, TRACK_DT_S)
    t = np.append(t, flight.t_final)
    return np.column_stack([t, flight.x(t), flight.y(t), flight.z(t) - elevation_m])


def _summary(flight, elevation_m):
    aoa = flight.angle_of_attack.source
    t_rail, t_apo = flight.out_of_rail_time, flight.apogee_time
    asc = aoa[(aoa[:, 0] >= t_rail) & (aoa[:, 0] <= t_apo)]
    fast = asc[flight.free_stream_speed(asc[:, 0]) >= AOA_MIN_AIRSPEED_M_S]
    i, j = int(np.argmax(asc[:, 1])), int(np.argmax(fast[:, 1]))
    s = {
        "apogee_agl_m": flight.apogee - elevation_m, "apogee_asl_m": flight.apogee,
        "apogee_time_s": flight.apogee_time, "apogee_x_east_m": flight.apogee_x, "apogee_y_north_m": flight.apogee_y,
        "landing_x_east_m": flight.x_impact, "landing_y_north_m": flight.y_impact, "landing_time_s": flight.t_final,
        "landing_vz_m_s": flight.impact_velocity,
        "out_of_rail_time_s": t_rail, "out_of_rail_speed_m_s": flight.out_of_rail_velocity,
        "out_of_rail_angle_of_attack_deg": float(flight.angle_of_attack(t_rail)),
        "max_speed_m_s": flight.max_speed, "max_speed_time_s": flight.max_speed_time,
        "burn_out_time_s": flight.rocket.motor.burn_out_time,
        "max_angle_of_attack_ascent_deg": asc[i, 1], "max_angle_of_attack_ascent_time_s": asc[i, 0],
        "max_angle_of_attack_ascent_airspeed_ge_20_m_s_deg": fast[j, 1],
        "max_angle_of_attack_ascent_airspeed_ge_20_m_s_time_s": fast[j, 0],
        "angle_of_attack_note": ("rocketpy's Flight.angle_of_attack (total angle between the body axis and the "
                                 "freestream, deg) at the solver's time steps from rail exit to apogee; its maximum "
                                 "is at rail exit (wind large against the speed) or at apogee (airspeed near zero), "
                                 "so the maximum while the airspeed is >= 20 m/s is given too"),
        "parachute_events": [{"name": p.name, "trigger_time_s": t} for t, p in flight.parachute_events],
    }
    if flight.simulation_mode == "6 DOF":
        s["initial_static_margin_cal"] = float(flight.rocket.static_margin(0))
    return {k: (float(v) if isinstance(v, (float, np.floating, int)) and not isinstance(v, bool) else v)
            for k, v in s.items()}


def fly(name, noise=NO_NOISE, mode="6 DOF", seed=None):
    from rocketpy import Flight

    if seed is not None:
        np.random.seed(seed)
    build, _ = ROCKETS[name]
    env, rocket, kw, geometry, setup = build(noise)
    t0 = time.perf_counter()
    flight = Flight(rocket=rocket, environment=env, simulation_mode=mode, **kw)
    wall = time.perf_counter() - t0
    return flight, env, rocket, geometry, setup, wall


def fly_legacy(name):
    """The notebook's flight with two rocketpy changes made after its stored outputs undone.

    Coriolis acceleration (rocketpy PR #799, 2025-07) off, and the parachutes' added mass of rocketpy
    before PR #835 (2025-09): ``ma = rho * (4/3) pi 1.5**3`` for every parachute, written in 1.13's
    ``c * rho * (2/3) pi r**2 h`` with r = h = 1.5 * 2**(1/3) m and c = 1. Noise stays off. Only a
    check that the notebook's printed numbers are reproduced; not a reference.
    """
    from rocketpy import Flight

    env, rocket, kw, *_ = ROCKETS[name][0](NO_NOISE)
    env.earth_rotation_vector = [0.0, 0.0, 0.0]
    for chute in rocket.parachutes:
        chute.radius = chute.height = 1.5 * 2 ** (1 / 3)
        chute.added_mass_coefficient = 1.0
    flight = Flight(rocket=rocket, environment=env, **kw)
    keys = ("apogee_agl_m", "apogee_time_s", "apogee_x_east_m", "apogee_y_north_m", "landing_x_east_m",
            "landing_y_north_m", "landing_time_s", "parachute_events")
    s = _summary(flight, env.elevation)
    return {k: s[k] for k in keys}


def _wind(env, top_agl_m):
    """The Environment's wind (ERA5 or constant) at the pad's site from the ground to top_agl_m every 100 m
    (velocity it blows towards)."""
    rows = []
    for h in np.arange(0.0, top_agl_m + 1.0, 100.0):
        z = env.elevation + h
        rows.append([float(h), round(float(env.wind_velocity_x(z)), 3), round(float(env.wind_velocity_y(z)), 3)])
    return {"columns": ["height_agl_m", "wind_velocity_x_east_m_s", "wind_velocity_y_north_m_s"], "rows": rows,
            "note": "rocketpy Environment.wind_velocity_x/y: the velocity of the air (towards east/north)"}


def _aoa_samples(flight):
    t = np.arange(flight.out_of_rail_time, flight.apogee_time, 0.5)
    return {"columns": ["time_s", "angle_of_attack_deg"],
            "rows": [[round(float(a), 3), round(float(b), 3)] for a, b in zip(t, flight.angle_of_attack(t))]}


def _derived(rocket, flight):
    out = {"center_of_dry_mass_position_m": float(rocket.center_of_dry_mass_position),
           "loaded_mass_kg": float(rocket.total_mass(0)), "dry_mass_with_motor_kg": float(rocket.dry_mass),
           "center_of_mass_position_t0_m": float(rocket.center_of_mass(0)),
           "center_of_pressure_position_mach0_m": float(rocket.cp_position(0)),
           "static_margin_t0_cal": float(rocket.static_margin(0)),
           "static_margin_burnout_cal": float(rocket.static_margin(rocket.motor.burn_out_time)),
           "dry_inertia_with_motor_kg_m2": {"I11": float(rocket.dry_I_11), "I33": float(rocket.dry_I_33)},
           "surfaces": []}
    for surface, position in rocket.aerodynamic_surfaces:
        ref = (surface.rocket_radius / rocket.radius) ** 2
        out["surfaces"].append({"name": surface.name, "cn_alpha_mach0_per_rad": float(ref * surface.clalpha(0)),
                                "center_of_pressure_position_m": float(position.z - rocket._csys * surface.cp[2])})
    out["note"] = "computed by rocketpy from the geometry, in the notebook's coordinate system (Barrowman-type)"
    return out


def run(name, with_noise=False):
    _, notebook = ROCKETS[name]
    OUT.mkdir(parents=True, exist_ok=True)
    result = {"rocket": name, "source": f"rocketpy {importlib.metadata.version('rocketpy')} 6-DOF, made by "
              "bench/rocketpy_6dof_refs.py (regression values of rocketpy, not measurements)",
              "rocketpy_version": importlib.metadata.version("rocketpy"),
              "notebook": {"repo": NOTEBOOK_REPO, "path": notebook, "commit": NOTEBOOK_COMMIT},
              "deviations_from_notebook": [
                  f"parachute noise (0, 0, 0) Pa instead of {NOTEBOOK_NOISE_PA} (mean, std, correlation): deterministic triggers",
                  *(["file paths: the flightlogs/ copy of the motor file (sha256 equal to the repository's)",
                     NOT_NOTEBOOK[name]] if name in NOT_NOTEBOOK else
                    ["file paths: the flightlogs/ copies of the motor and ERA5 files (sha256 equal to the repository's)"]),
              ],
              "rocketpy_1_13_notes": [
                  "no API change was needed: every notebook call runs unchanged in rocketpy 1.13",
                  "rocketpy 1.13 adds parachute added mass (Parachute radius from cd_s / (1.4 pi), porosity 0.0432: "
                  "added-mass coefficient ~1.0); the notebook's stored outputs predate it (rocketpy PR #835, 2025-09): "
                  "before, every parachute had the added mass of a 1.5 m sphere of air",
                  *([] if name in NOT_NOTEBOOK else [
                      "the notebook's dictionary='ECMWF' does not match these (older) ERA5 files' variable names: "
                      "rocketpy 1.13 warns and falls back to its built-in 'ECMWF_v0' mapping by itself (kept as the "
                      "notebook has it)"]),
                  "rocketpy 1.13 adds the Coriolis acceleration (PR #799, 2025-07), also after the stored outputs",
              ]}
    for mode, key in (("6 DOF", "6dof"), ("3 DOF", "3dof")):
        flight, env, rocket, geometry, setup, wall = fly(name, mode=mode)
        track = _track(flight, env.elevation)
        np.savetxt(OUT / f"{name}_{key}_track.csv", track, delimiter=",", fmt="%.3f",
                   header="time_s,x_east_m,y_north_m,z_agl_m", comments="")
        summary = _summary(flight, env.elevation)
        summary["track_csv"] = f"{name}_{key}_track.csv"
        summary["wall_time_s"] = round(wall, 2)
        summary["angle_of_attack_ascent_every_0p5s"] = _aoa_samples(flight)
        result[f"flight_{key}"] = summary
        if key == "6dof":
            setup["environment"]["wind_profile"] = _wind(env, summary["apogee_agl_m"] + 100.0)
            result["setup"] = setup
            result["geometry"] = geometry
            result["rocketpy_derived"] = _derived(rocket, flight)
        print(f"{name} {mode}: apogee {summary['apogee_agl_m']:.2f} m AGL at {summary['apogee_time_s']:.2f} s "
              f"({summary['apogee_x_east_m']:.1f} E, {summary['apogee_y_north_m']:.1f} N); landing "
              f"{summary['landing_x_east_m']:.1f} E {summary['landing_y_north_m']:.1f} N at "
              f"{summary['landing_time_s']:.2f} s; {wall:.1f} s wall")
    result["flight_3dof"]["note"] = ("Flight(..., simulation_mode='3 DOF') with the same Rocket: attitude fixed at the "
                                     "rail's (no weathercock_coeff on a Rocket), the surfaces' forces act on the point mass")
    if name not in NOT_NOTEBOOK:
        result["notebook_output_with_noise"] = NOTEBOOK_OUTPUT[name]
        result["notebook_reproduction_legacy_physics"] = {
            "note": ("why flight_6dof differs from the notebook's printed output: the same flight with Coriolis off and "
                     "the pre-2025-09 parachute added mass (see fly_legacy in the script) reproduces it; the rest "
                     "(< 1 m, < 0.1 s) is the notebook's parachute noise"),
            **fly_legacy(name)}
    if with_noise:
        runs = []
        for seed in range(1, 6):
            flight, env, *_rest, wall = fly(name, noise=NOTEBOOK_NOISE_PA, seed=seed)
            runs.append({"numpy_seed": seed, "apogee_agl_m": float(flight.apogee - env.elevation),
                         "landing_x_east_m": float(flight.x_impact), "landing_y_north_m": float(flight.y_impact),
                         "landing_time_s": float(flight.t_final),
                         "parachute_trigger_times_s": [float(t) for t, _p in flight.parachute_events]})
            print(f"  noise seed {seed}: {runs[-1]}")
        result["with_notebook_noise"] = runs
    (OUT / f"{name}.json").write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    for name in args or list(ROCKETS):
        if name not in ROCKETS:
            raise SystemExit(f"rocket {name!r}: not one of {', '.join(ROCKETS)}")
        run(name, with_noise="--noise" in sys.argv)
