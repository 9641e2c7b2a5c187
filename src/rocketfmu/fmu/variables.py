"""The FMUs' variables: names, types, units and descriptions, one source for every kind of FMU.

The Python FMUs' entry scripts (fmu_build/) and the native FMUs (fmu/native) both register these;
types are letters: "r" Real, "i" Integer, "b" Boolean, "s" String.  Standard library only.
"""

ROCKET_PARAMETERS = [
    # (name, type, unit, description)
    ("preset", "s", None, "Shipped rocket: enterprise, irec, intro, model, mostly-harmless, jot-at, ndrt-2020, "
                             "bella-lui-2020"),
    ("rocket_file", "s", None, "Path to a rocket TOML file; overrides preset when not empty. A relative path is "
                                  "looked for in the working directory first, then in the FMU's resources. An FMU "
                                  "built with --rocket: the default is its packed rocket, always read from the "
                                  "resources"),
    ("frame", "i", None, "Frame: 1 = xy, 2 = pp (velocity-aligned)"),
    ("method", "i", None, "Method: 1 = euler, 2 = rk4, 3 = rk45"),
    ("dt", "r", "s", "Internal step: fixed step of euler/rk4, largest step of rk45"),
    ("rtol", "r", None, "rk45 relative (and absolute) tolerance"),
    ("launch_angle", "r", "deg", "Launch angle above the horizontal, 0-90; -1 = the rocket file's"),
    ("rail_length", "r", "m", "Launch rail length; -1 = the rocket file's"),
    ("site_elevation", "r", "m", "Launch-site elevation above sea level; -1000 or less = the rocket file's"),
    ("deflection", "b", None, "Apply launch-rod deflection (needs the rocket's rod radius)"),
    ("thrust_scale", "r", None, "Multiplies the thrust (>= 0)"),
    ("cd_scale", "r", None, "Multiplies the drag coefficient (> 0)"),
    # Named cd_constant, not cd: FMI names must be unique and the output is cd.
    ("cd_constant", "r", None, "Constant Cd replacing the drag model when > 0"),
    ("dry_mass_scale", "r", None, "Multiplies every structure mass (> 0)"),
    ("heading", "r", "deg", "Launch azimuth, clockwise from north, 0-360; -1 = the rocket file's"),
    ("latitude", "r", "deg", "Launch-site latitude (north); -1000 = the rocket file's"),
    ("longitude", "r", "deg", "Launch-site longitude (east); -1000 = the rocket file's"),
    ("launch_time", "s", None, "UTC launch time, ISO 8601 (e.g. 2020-02-23T16:00Z); empty = the rocket file's"),
    ("attitude", "b", None, "Fly the rocket's attitude (weathercocking) when its file has the data ([geometry] "
                            "with a CG, or [stability]); false: the point mass whose thrust follows its path"),
    ("atmosphere_file", "s", None, "The day's air: ERA5 netCDF (needs netCDF4 in the host's Python), a Wyoming "
                                      "sounding or a CSV profile; absolute, or relative to the working directory, "
                                      "else to the FMU's resources; "
                                      "empty = the rocket file's, else US 1976"),
]
ROCKET_INPUTS = [
    ("wind_speed", "m/s", "Horizontal wind along the launch heading (+x); drag acts on the air-relative velocity"),
    ("chute_cd_area", "m2", "Drag area Cd*A added by a recovery device"),
    ("wind_east", "m/s", "Wind towards the east, added to wind_speed and the atmosphere's wind"),
    ("wind_north", "m/s", "Wind towards the north, added likewise"),
]
#: Each output's exact meaning: frame, unit, sign.  The pad's axes are east-north-up; "along the
#: heading" is the horizontal axis at the launch azimuth (parameter heading, clockwise from
#: north).  Velocities are relative to the ground, not the air.  Once landed the rocket is at
#: rest: every velocity and acceleration output is 0.
ROCKET_OUTPUTS = [
    ("x", "r", "m", "Position along the launch heading from the pad (downrange, + ahead); not the horizontal "
                     "distance: a crosswind drift is in east/north only"),
    ("altitude", "r", "m", "Altitude above ground level (the pad), + up"),
    ("vx", "r", "m/s", "Ground velocity component along the launch heading (+ ahead); not the horizontal speed: "
                        "in a pure crosswind it stays 0 while v_east/v_north show the drift; 0 once landed"),
    ("vy", "r", "m/s", "Vertical ground velocity, + up (= v_up); 0 once landed"),
    ("speed", "r", "m/s", "Ground speed: magnitude of the 3-D ground velocity; 0 once landed"),
    ("flight_angle", "r", "deg", "Flight-path angle of the ground velocity above the horizontal (+ climbing); "
                                  "the launch angle before lift-off, 0 once landed"),
    ("acceleration", "r", "m/s2", "Magnitude of the kinematic acceleration dv/dt (gravity included: about 9.8 "
                                   "in free fall), not an accelerometer reading (see specific_force); 0 once landed"),
    ("mass", "r", "kg", "Mass"),
    ("thrust", "r", "N", "Thrust"),
    ("cd", "r", None, "Drag coefficient in use"),
    ("mach", "r", None, "Mach number of the air-relative speed"),
    ("dynamic_pressure", "r", "Pa", "Dynamic pressure of the air-relative speed"),
    ("stage", "i", None, "Active stage (1 = bottom)"),
    ("phase", "i", None, "Phase: 0 pad, 1 rail, 2 powered, 3 coast, 4 descent, 5 landed"),
    ("landed", "b", None, "True once the rocket is on the ground (the state then stays frozen, at rest)"),
    ("apogee", "r", "m", "Highest altitude above ground so far"),
    ("apogee_time", "r", "s", "Time of apogee (-1 before it)"),
    ("landing_time", "r", "s", "Time of ground impact (-1 before it)"),
    ("east", "r", "m", "Position east of the pad (+ east, - west)"),
    ("north", "r", "m", "Position north of the pad (+ north, - south)"),
    ("v_east", "r", "m/s", "Ground velocity towards the east (+ east, - west); 0 once landed"),
    ("v_north", "r", "m/s", "Ground velocity towards the north (+ north, - south); 0 once landed"),
    ("v_up", "r", "m/s", "Vertical ground velocity, + up (= vy); 0 once landed"),
    ("specific_force", "r", "m/s2", "What an accelerometer along the rocket's axis reads: (a - g) along the "
                                     "axis, + towards the nose (the rail's axis on the rail, so g*sin(launch angle) "
                                     "at rest there; the velocity's in flight, reversed after apogee: nose up under "
                                     "a parachute); 0 once landed"),
    ("landing_speed", "r", "m/s", "Ground speed at impact (-1 before it; speed itself is 0 once landed)"),
    ("pressure", "r", "Pa", "Static pressure of the air at the rocket (what a barometer reads): the day's air "
                            "when the rocket has a weather table, else the US 1976 standard atmosphere"),
    ("temperature", "r", "K", "Static temperature of the air at the rocket, from the same air as pressure"),
]

#: The axis' outputs (issue 23), of the Python and the native RocketFMU: appended after the other
#: outputs (the native FMU: after its first release's variables, fmu.native.description.variables), so
#: older value references stay put.
ROCKET_ATTITUDE_OUTPUTS = [
    ("angle_of_attack", "r", "deg", "Angle between the rocket's axis and the air-relative velocity, 0-180. A rocket "
                                    "with attitude (geometry with a CG, or [stability]): its axis is a state that "
                                    "weathercocks; without: the point mass' thrust direction (the rail's, then the "
                                    "flight path's). Under a parachute the axis is not modelled: 0"),
    ("pitch", "r", "deg", "The axis' elevation above the horizontal (90 = vertical); held from a parachute's "
                          "opening on"),
    ("yaw", "r", "deg", "The axis' azimuth, clockwise from north, 0-360 (the launch heading while vertical)"),
]

#: The air brakes' input (issue 24): in the Python RocketFMU registered after every other
#: variable (fmu_build/rocketfmu_rocket.py), so older value references stay put; the native RocketFMU's
#: too, after its attitude states (fmu.native.description.variables).  (name, unit, description)
#: as ROCKET_INPUTS.
ROCKET_AIRBRAKE_INPUTS = [
    ("airbrake_level", "1", "Air brakes' deployment level, 0 (closed) to 1 (open), held between communication "
                            "points: the drag of the rocket file's [airbrakes] table (bilinear in level and Mach). "
                            "Outside 0..1, not finite, or > 0 for a rocket without [airbrakes]: refused with an "
                            "error naming the value (the Python FMU at the step, fmi2Discard; the native one at "
                            "fmi2SetReal, as its other inputs)"),
]

#: The RocketFMU parameters the native FMU has (its rocket and weather are embedded at build time:
#: no rocket_file, atmosphere_file, launch time or site; the preset selects among embedded rockets).
NATIVE_ROCKET_PARAMETERS = ("preset", "frame", "method", "dt", "rtol", "launch_angle", "rail_length", "heading",
                            "deflection", "thrust_scale", "cd_scale")


RECOVERY_PARAMETERS = [
    ("drogue_cd_area", "m2", "Drogue drag area Cd*A (0 = none)", "drogue_cd_area_m2"),
    ("drogue_delay", "s", "Drogue deployment delay after apogee", "drogue_delay_s"),
    ("main_cd_area", "m2", "Main drag area Cd*A (0 = none)", "main_cd_area_m2"),
    ("main_altitude", "m", "Main deploys on descent below this altitude AGL", "main_altitude_m"),
    ("main_delay", "s", "Main deployment delay after passing main_altitude", "main_delay_s"),
]
RECOVERY_INPUTS = [("altitude", "m", "Altitude above ground"), ("vertical_velocity", "m/s", "Vertical velocity (up +)")]

RECOVERY_OUTPUTS = [
    ("cd_area", "r", "m2", "Drag area of the open parachutes"),
    ("drogue_deployed", "b", None, "Drogue open"),
    ("main_deployed", "b", None, "Main open"),
    ("drogue_time", "r", "s", "Drogue deployment time (-1 before it)"),
    ("main_time", "r", "s", "Main deployment time (-1 before it)"),
    ("apogee_time", "r", "s", "Detected apogee time (-1 before it)"),
]


#: The Controller FMU (AirbrakeController.fmu, issue 24): the built-in air-brake controller of
#: flight.airbrakes as an FMU, an adapter over fmu.slaves.AirbrakeControllerModel.  Sentinels (-1)
#: take the rocket file's [airbrakes] value.  (name, type, unit, description)
CONTROLLER_PARAMETERS = [
    ("preset", "s", None, "Shipped rocket the controller knows (the same names as RocketFMU's); the presets have no "
                          "[airbrakes]: set rocket_file"),
    ("rocket_file", "s", None, "Path to the rocket TOML file with an [airbrakes] table (the RocketFMU's rocket_file); "
                               "overrides preset when not empty. Relative: the working directory first, then the "
                               "FMU's resources. What the controller knows of its rocket is this file as built: mass "
                               "after burnout, Cd(Mach), area, the brakes' table, the site and atmosphere (not the "
                               "RocketFMU's scales, site or weather parameters)"),
    ("target_apogee", "r", "m", "The built-in apogee-targeting controller's target apogee, m AGL, when > 0 (also on a "
                                "rocket file that flies a schedule: the target replaces it); <= 0 (default -1): the "
                                "rocket file's target_apogee_m, or its schedule when it has one"),
    ("sampling_rate", "r", "Hz", "Samples at t = k / sampling_rate and holds the level between; <= 0 (default -1): "
                                 "the rocket file's sampling_rate_hz"),
    ("max_rate", "r", "1/s", "The actuator's largest change of level per second (at most max_rate / sampling_rate a "
                             "sample); 0: unlimited; < 0 (default -1): the rocket file's max_rate_per_s (unlimited "
                             "when it has none)"),
    ("sensor_noise", "r", "m", "Standard deviation of Gaussian noise on the altitude reading (the vertical velocity "
                               "is then the difference of two noisy altitudes over the sampling period); 0: exact; "
                               "< 0 (default -1): the rocket file's sensor_noise_m. Built-in controller only"),
    ("sensor_delay", "r", "s", "Age of the reading the controller acts on (the latest at least this old); < 0 "
                               "(default -1): the rocket file's sensor_delay_s. Built-in controller only"),
    ("seed", "i", None, "The noise's random seed (>= 0); < 0 (default -1): the rocket file's seed, or a fresh one at "
                        "each initialization when it has none"),
    ("deploy_after_burnout", "b", None, "Keep the brakes closed until the last motor burns out. Not set by the host: "
                                        "the rocket file's deploy_after_burnout (the FMU of 'fmu build --rocket F': "
                                        "F's value is the start value)"),
]
#: (name, unit, description), Real.
CONTROLLER_INPUTS = [
    ("altitude", "m", "Altitude above ground level (the pad), + up: RocketFMU's altitude"),
    ("vertical_velocity", "m/s", "Vertical velocity, + up: RocketFMU's vy"),
]
CONTROLLER_OUTPUTS = [
    ("airbrake_level", "r", "1", "Air brakes' deployment level, 0 (closed) to 1 (open), decided at the sampling "
                                 "instants and held between them: RocketFMU's airbrake_level"),
    ("predicted_apogee", "r", "m", "Built-in controller: the apogee predicted at the last sample with the brakes "
                                   "closed (m AGL); -1 before the first prediction after burnout and with a schedule"),
    ("target", "r", "m", "The target apogee flown, m AGL; -1 when flying a schedule"),
    ("mode", "i", None, "What the controller flies: 1 = the rocket file's schedule (time-based: the inputs serve "
                        "apogee detection only), 2 = the built-in apogee-targeting controller"),
    ("retracted", "b", None, "True once apogee was seen (the vertical velocity turned negative): the brakes are "
                             "closed from then on"),
]
