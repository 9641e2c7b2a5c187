"""Save the comparison blueprint of rocketfmu as a Rerun .rbl file (thin over rocketfmu.outputs.rerun).

    python viz/blueprint.py OUT.rbl [--airbrakes]

The blueprint lays out altitude, vertical velocity and acceleration against time for the
predicted (/sim) and recorded (/flight) sides, the 3-D paths and the map with moving markers, the events
and the metrics document; open it in the viewer over any recording that uses those entities.
--airbrakes adds the air brakes' level against time (/sim/airbrake_level, /flight/airbrake_level),
as a recording of an air-brake flight gets by itself.
"""

import argparse

import numpy as np

from rocketfmu.analysis.compare import Track
from rocketfmu.outputs.rerun import blueprint


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--airbrakes", action="store_true", help="with the air brakes' level plot")
    args = ap.parse_args()
    one = np.zeros(1)
    tracks = [Track("predicted", "predicted", one, one, one), Track("recorded", "recorded", one, one, one)]
    blueprint(tracks, airbrakes=args.airbrakes).save("rocketfmu", args.out)
    print(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
