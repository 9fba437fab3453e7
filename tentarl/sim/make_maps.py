"""Generate ``configs/map/*.yaml`` from the tables of MAPS.md (the authors' worlds, as numbers).

The tables below are copied verbatim from ``shared/spec/MAPS.md`` (tentabot master 9ec8798, see that
file for sources); the code turns each object type into the boxes and cylinders documented in
``docs/maps.md`` and writes one validated YAML file per map. Run from the repository root::

    python -m tentarl.sim.make_maps            # writes configs/map/*.yaml
    python -m tentarl.sim.make_maps --check    # fails if a shipped file differs from the tables

Every run also compares the footprint of each wall block and object we build with the footprint
columns of MAPS.md (within 0.02 m; the deliberately smaller cone, barrel, hydrant and mailbox
approximations are skipped) and fails on a mismatch.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import yaml

from tentarl.sim.maps import BoxObstacle, CylinderObstacle, MapSpec, PedestrianGroup, Region, map_from_dict

WALLS_A = """
| # | cx | cy | yaw (rad) | footprint x | footprint y |
|---|---|---|---|---|---|
| 1 | -1.510 | -2.498 | 0.0000 | -3.01..-0.01 | -3.00..-2.00 |
| 2 | 1.492 | -2.496 | 0.0000 | -0.01..2.99 | -3.00..-2.00 |
| 3 | -1.503 | 2.508 | 0.0000 | -3.00..0.00 | 2.01..3.01 |
| 4 | 1.501 | 2.513 | 0.0000 | 0.00..3.00 | 2.01..3.01 |
| 5 | -3.513 | -1.503 | 1.5694 | -4.01..-3.01 | -3.00..0.00 |
| 6 | -3.502 | 1.502 | 1.5694 | -4.00..-3.00 | 0.00..3.00 |
| 7 | 3.488 | -1.478 | 1.5694 | 2.99..3.99 | -2.98..0.02 |
| 8 | 3.498 | 1.514 | 1.5694 | 3.00..4.00 | 0.01..3.01 |
"""

OBS_T0S = """
| obj | type | cx | cy | yaw | footprint x | footprint y | note |
|---|---|---|---|---|---|---|---|
| ubox | BOX1 | 1.504 | -0.500 | -0.001 | 1.00..2.00 | -1.00..0.00 |  |
| ubox_0 | BOX1 | -1.516 | 0.040 | 0.000 | -2.02..-1.02 | -0.46..0.54 |  |
"""

WALLS_B = """
| # | cx | cy | yaw (rad) | footprint x | footprint y |
|---|---|---|---|---|---|
| 1 | -4.513 | -5.505 | 0.0000 | -6.01..-3.01 | -6.00..-5.00 |
| 2 | -1.510 | -5.500 | 0.0000 | -3.01..-0.01 | -6.00..-5.00 |
| 3 | 1.492 | -5.508 | 0.0000 | -0.01..2.99 | -6.01..-5.01 |
| 4 | 4.493 | -5.506 | 0.0000 | 2.99..5.99 | -6.01..-5.01 |
| 5 | -4.509 | 5.491 | 0.0000 | -6.01..-3.01 | 4.99..5.99 |
| 6 | -1.503 | 5.494 | 0.0000 | -3.00..0.00 | 4.99..5.99 |
| 7 | 1.501 | 5.492 | 0.0000 | 0.00..3.00 | 4.99..5.99 |
| 8 | 4.506 | 5.497 | 0.0000 | 3.01..6.01 | 5.00..6.00 |
| 9 | -6.518 | -4.501 | 1.5694 | -7.02..-6.02 | -6.00..-3.00 |
| 10 | -6.518 | -1.509 | 1.5694 | -7.02..-6.02 | -3.01..-0.01 |
| 11 | -6.524 | 1.489 | 1.5694 | -7.02..-6.02 | -0.01..2.99 |
| 12 | -6.521 | 4.495 | 1.5726 | -7.02..-6.02 | 2.99..5.99 |
| 13 | 6.505 | -4.492 | 1.5694 | 6.00..7.00 | -5.99..-2.99 |
| 14 | 6.496 | -1.482 | 1.5694 | 6.00..7.00 | -2.98..0.02 |
| 15 | 6.500 | 1.510 | 1.5694 | 6.00..7.00 | 0.01..3.01 |
| 16 | 6.505 | 4.509 | 1.5694 | 6.01..7.01 | 3.01..6.01 |
"""

OBS_T1S = """
| obj | type | cx | cy | yaw | footprint x | footprint y | note |
|---|---|---|---|---|---|---|---|
| jb | JB-L | 4.131 | 0.407 | 1.573 | 3.72..4.54 | -1.63..2.44 |  |
| jb_0 | JB-L | -1.615 | 3.013 | 0.000 | -3.65..0.42 | 2.61..3.42 |  |
| cone_1 | CONE | -1.214 | -3.069 | 0.000 | -1.47..-0.96 | -3.32..-2.82 | movable |
| cone | CONE | 5.719 | -2.098 | 0.000 | 5.47..5.97 | -2.35..-1.85 | movable |
| cone_0 | CONE | 1.220 | -2.055 | 0.000 | 0.97..1.47 | -2.31..-1.80 | movable |
| cone_2 | CONE | 0.790 | -1.614 | 0.000 | 0.54..1.04 | -1.87..-1.36 | movable |
| cone_3 | CONE | 0.363 | -1.161 | 0.000 | 0.11..0.61 | -1.41..-0.91 | movable |
| cone_4 | CONE | -0.087 | -0.723 | 0.000 | -0.34..0.16 | -0.97..-0.47 | movable |
| cone_5 | CONE | 2.053 | 1.800 | 0.000 | 1.80..2.30 | 1.55..2.05 | movable |
| cone_6 | CONE | 2.062 | 2.336 | 0.000 | 1.81..2.31 | 2.08..2.59 | movable |
| cone_7 | CONE | 2.049 | 2.864 | 0.000 | 1.80..2.30 | 2.61..3.11 | movable |
| cone_8 | CONE | 2.050 | 1.262 | 0.000 | 1.80..2.30 | 1.01..1.51 | movable |
| cone_9 | CONE | 4.123 | 2.691 | 0.001 | 3.87..4.37 | 2.44..2.94 | movable |
| jb_1 | JB-L | -4.148 | -0.850 | 1.576 | -4.56..-3.73 | -2.89..1.18 |  |
| jb_2 | JB-L | -3.335 | -0.862 | 1.574 | -3.75..-2.92 | -2.90..1.17 |  |
| cone_10 | CONE | 2.989 | -2.976 | 0.000 | 2.74..3.24 | -3.23..-2.72 | movable |
| cone_11 | CONE | -1.734 | 4.720 | 0.000 | -1.98..-1.48 | 4.47..4.97 | movable |
| cone_12 | CONE | -5.744 | 1.757 | 0.000 | -5.99..-5.49 | 1.51..2.01 | movable |
"""

OBS_T2D = """
| obj | type | cx | cy | yaw | footprint x | footprint y | note |
|---|---|---|---|---|---|---|---|
| ojb | JB-S | -2.829 | -2.489 | 0.000 | -3.13..-2.53 | -3.42..-1.62 |  |
| ojbc | JB-S | -2.827 | -0.718 | 0.000 | -3.13..-2.52 | -1.65..0.15 |  |
| ojb_0 | JB-S | -0.477 | -1.420 | -1.566 | -1.41..0.39 | -1.73..-1.11 |  |
| ojb_0c | JB-S | -0.464 | -2.842 | -1.566 | -1.40..0.41 | -3.15..-2.53 |  |
| cyl | CYL | 2.495 | 2.924 | 0.000 | 2.22..2.77 | 2.65..3.20 |  |
| cyl_0 | CYL | 3.275 | 1.518 | 0.000 | 3.00..3.55 | 1.24..1.80 |  |
| cyl_2 | CYL | -2.303 | 4.663 | 0.000 | -2.58..-2.02 | 4.38..4.94 |  |
| cyl_3 | CYL | -5.574 | 1.868 | 0.000 | -5.85..-5.30 | 1.59..2.15 |  |
| cyl_4 | CYL | 0.745 | -1.428 | 0.000 | 0.47..1.02 | -1.71..-1.15 |  |
| cyl_5 | CYL | -5.582 | 1.244 | 0.000 | -5.86..-5.30 | 0.97..1.52 |  |
| cyl_7 | CYL | 3.607 | 4.684 | 0.000 | 3.33..3.89 | 4.40..4.96 |  |
| ojb_0c_0 | JB-S | 5.170 | 1.967 | -2.629 | 4.45..5.86 | 1.06..2.93 |  |
| cyl_1 | CYL | 5.652 | 0.223 | 0.000 | 5.37..5.93 | -0.06..0.50 |  |
| ojbcc | JB-S | -2.311 | 3.487 | 0.000 | -2.61..-2.01 | 2.56..4.36 |  |
"""

WALLS_V = """
| # | cx | cy | yaw (rad) | footprint x | footprint y |
|---|---|---|---|---|---|
| 1 | -0.464 | -7.009 | 0.0000 | -1.96..1.04 | -7.51..-6.51 |
| 2 | 2.510 | -7.002 | 0.0000 | 1.01..4.01 | -7.50..-6.50 |
| 3 | 5.501 | -6.995 | 0.0000 | 4.00..7.00 | -7.50..-6.50 |
| 4 | 8.454 | -6.989 | 0.0000 | 6.95..9.95 | -7.49..-6.49 |
| 5 | 11.448 | -6.976 | 0.0000 | 9.95..12.95 | -7.48..-6.48 |
| 6 | 14.430 | -6.962 | 0.0000 | 12.93..15.93 | -7.46..-6.46 |
| 7 | 17.419 | -6.969 | 0.0000 | 15.92..18.92 | -7.47..-6.47 |
| 8 | 20.419 | -6.976 | 0.0000 | 18.92..21.92 | -7.48..-6.48 |
| 9 | 23.386 | -6.985 | 0.0000 | 21.89..24.89 | -7.49..-6.49 |
| 10 | -7.498 | -4.007 | 0.0000 | -9.00..-6.00 | -4.51..-3.51 |
| 11 | -11.491 | -2.022 | 0.0000 | -12.99..-9.99 | -2.52..-1.52 |
| 12 | -3.505 | -1.992 | 0.0000 | -5.00..-2.00 | -2.49..-1.49 |
| 13 | -0.525 | -1.981 | 0.0000 | -2.02..0.98 | -2.48..-1.48 |
| 14 | 2.477 | -1.977 | 0.0000 | 0.98..3.98 | -2.48..-1.48 |
| 15 | 5.475 | -1.971 | 0.0000 | 3.97..6.97 | -2.47..-1.47 |
| 16 | -11.453 | 1.957 | 0.0000 | -12.95..-9.95 | 1.46..2.46 |
| 17 | -3.479 | 1.985 | 0.0000 | -4.98..-1.98 | 1.49..2.49 |
| 18 | -2.544 | 2.023 | 0.0000 | -4.04..-1.04 | 1.52..2.52 |
| 19 | 0.499 | 3.016 | 0.0000 | -1.00..2.00 | 2.52..3.52 |
| 20 | 3.484 | 2.992 | 0.0000 | 1.98..4.98 | 2.49..3.49 |
| 21 | 5.220 | 2.948 | 0.0000 | 3.72..6.72 | 2.45..3.45 |
| 22 | -7.464 | 3.945 | 0.0000 | -8.96..-5.96 | 3.44..4.44 |
| 23 | -0.537 | 5.995 | 0.0000 | -2.04..0.96 | 5.50..6.50 |
| 24 | 2.474 | 6.015 | 0.0000 | 0.97..3.97 | 5.51..6.51 |
| 25 | 5.472 | 5.992 | 0.0000 | 3.97..6.97 | 5.49..6.49 |
| 26 | 8.444 | 5.991 | 0.0000 | 6.94..9.94 | 5.49..6.49 |
| 27 | 11.438 | 5.992 | 0.0000 | 9.94..12.94 | 5.49..6.49 |
| 28 | 14.438 | 5.990 | 0.0000 | 12.94..15.94 | 5.49..6.49 |
| 29 | 17.409 | 5.968 | 0.0000 | 15.91..18.91 | 5.47..6.47 |
| 30 | 20.393 | 5.975 | 0.0000 | 18.89..21.89 | 5.48..6.48 |
| 31 | 23.375 | 5.972 | 0.0000 | 21.88..24.88 | 5.47..6.47 |
| 32 | -12.446 | -0.027 | 1.5694 | -12.95..-11.95 | -1.53..1.47 |
| 33 | -11.439 | -0.015 | 1.5694 | -11.94..-10.94 | -1.52..1.48 |
| 34 | -9.484 | -3.018 | 1.5694 | -9.98..-8.98 | -4.52..-1.52 |
| 35 | -9.453 | 2.950 | 1.5694 | -9.95..-8.95 | 1.45..4.45 |
| 36 | -5.511 | -3.013 | 1.5694 | -6.01..-5.01 | -4.51..-1.51 |
| 37 | -5.467 | 2.970 | 1.5694 | -5.97..-4.97 | 1.47..4.47 |
| 38 | -2.517 | -0.029 | 1.5694 | -3.02..-2.02 | -1.53..1.47 |
| 39 | -1.464 | -6.040 | 1.5694 | -1.96..-0.96 | -7.54..-4.54 |
| 40 | -1.518 | -3.991 | 1.5694 | -2.02..-1.02 | -5.49..-2.49 |
| 41 | -1.503 | 0.000 | 1.5694 | -2.00..-1.00 | -1.50..1.50 |
| 42 | -1.498 | 3.985 | 1.5694 | -2.00..-1.00 | 2.49..5.49 |
| 43 | 6.476 | -5.260 | 1.5694 | 5.98..6.98 | -6.76..-3.76 |
| 44 | 6.470 | -3.971 | 1.5694 | 5.97..6.97 | -5.47..-2.47 |
| 45 | 6.496 | -1.482 | 1.5694 | 6.00..7.00 | -2.98..0.02 |
| 46 | 6.476 | -0.003 | 1.5694 | 5.98..6.98 | -1.50..1.50 |
| 47 | 6.500 | 1.510 | 1.5694 | 6.00..7.00 | 0.01..3.01 |
| 48 | 6.474 | 3.998 | 1.5694 | 5.97..6.97 | 2.50..5.50 |
| 49 | 15.439 | -4.962 | 1.5694 | 14.94..15.94 | -6.46..-3.46 |
| 50 | 15.429 | -1.970 | 1.5694 | 14.93..15.93 | -3.47..-0.47 |
| 51 | 15.421 | 0.986 | 1.5694 | 14.92..15.92 | -0.51..2.49 |
| 52 | 15.425 | 4.013 | 1.5694 | 14.92..15.92 | 2.51..5.51 |
| 53 | 25.328 | -5.009 | 1.5694 | 24.83..25.83 | -6.51..-3.51 |
| 54 | 25.332 | -2.010 | 1.5694 | 24.83..25.83 | -3.51..-0.51 |
| 55 | 25.338 | 0.988 | 1.5694 | 24.84..25.84 | -0.51..2.49 |
| 56 | 25.346 | 3.970 | 1.5694 | 24.85..25.85 | 2.47..5.47 |
"""

OBS_V = """
| obj | type | cx | cy | yaw | footprint x | footprint y | note |
|---|---|---|---|---|---|---|---|
| table | TABLE | 18.084 | -1.892 | 0.000 | 17.33..18.83 | -2.29..-1.49 |  |
| table_0 | TABLE | 8.861 | -1.414 | 0.000 | 8.11..9.61 | -1.81..-1.01 |  |
| table_marble | MARBLE | 12.566 | 3.929 | 0.000 | 11.26..13.87 | 2.86..4.76 | z=0.648 |
| table_marble_0 | MARBLE | 22.489 | 3.888 | 0.000 | 21.18..23.79 | 2.81..4.72 | z=0.648 |
| cafe_table | CAFE | 19.270 | -4.706 | 0.000 | 18.81..19.73 | -5.16..-4.25 |  |
| cafe_table_0 | CAFE | 10.137 | -3.988 | 0.000 | 9.68..10.59 | -4.44..-3.53 |  |
| lamp | LAMP | 17.181 | 2.899 | 0.000 | 17.09..17.27 | 2.83..3.00 | z=-0.337 |
| lamp_0 | LAMP | 7.968 | 3.490 | 0.000 | 7.88..8.06 | 3.42..3.60 |  |
| postbox | POSTBOX | 8.837 | 2.733 | 0.000 | 8.54..9.13 | 2.43..3.04 |  |
| postbox_0 | POSTBOX | 18.559 | 2.475 | 0.000 | 18.27..18.85 | 2.17..2.78 |  |
| fire_hydrant_1 | HYDRANT | 8.840 | -1.293 | 0.000 | 8.63..9.05 | -1.50..-1.08 |  |
| fire_hydrant_2 | HYDRANT | 18.071 | -1.789 | 0.000 | 17.86..18.28 | -2.00..-1.58 |  |
| Mailbox_1 | MAILBOX | 17.580 | -4.361 | 0.000 | 17.52..17.65 | -4.52..-4.17 | movable |
| Mailbox_2 | MAILBOX | 8.136 | -4.349 | 0.000 | 8.07..8.21 | -4.51..-4.15 | movable |
| tablec | TABLE | 22.730 | -0.994 | 0.000 | 21.98..23.48 | -1.39..-0.59 |  |
| tablec_0 | TABLE | 22.662 | -5.214 | 0.000 | 21.91..23.41 | -5.61..-4.81 |  |
| tablec_1 | TABLE | 12.873 | -1.329 | 0.000 | 12.12..13.62 | -1.73..-0.93 |  |
| tablec_2 | TABLE | 12.498 | -5.238 | 0.000 | 11.75..13.25 | -5.64..-4.84 |  |
| tablec_3 | TABLE | 22.713 | 0.381 | 0.000 | 21.96..23.46 | -0.02..0.78 |  |
| tablec_4 | TABLE | 12.876 | -0.069 | 0.000 | 12.13..13.63 | -0.47..0.33 |  |
| tablec_5 | TABLE | 12.875 | -2.700 | 0.000 | 12.12..13.62 | -3.10..-2.30 |  |
| tablec_6 | TABLE | 22.755 | -2.504 | 0.000 | 22.00..23.50 | -2.90..-2.10 |  |
| tablec_7 | TABLE | 18.067 | -0.680 | 0.000 | 17.32..18.82 | -1.08..-0.28 |  |
| tablec_8 | TABLE | 18.069 | 0.501 | 0.000 | 17.32..18.82 | 0.10..0.90 |  |
| tablec_9 | TABLE | 8.865 | -0.366 | 0.000 | 8.12..9.62 | -0.77..0.03 |  |
| tablec_10 | TABLE | 8.861 | 0.674 | 0.000 | 8.11..9.61 | 0.27..1.07 |  |
"""

WALLS_C = """
| # | cx | cy | yaw (rad) | footprint x | footprint y |
|---|---|---|---|---|---|
| 1 | -4.562 | -2.483 | 0.0000 | -6.06..-3.06 | -2.98..-1.98 |
| 2 | -1.616 | -2.486 | 0.0000 | -3.12..-0.12 | -2.99..-1.99 |
| 3 | 1.373 | -2.488 | 0.0000 | -0.13..2.87 | -2.99..-1.99 |
| 4 | 4.353 | -2.487 | 0.0000 | 2.85..5.85 | -2.99..-1.99 |
| 5 | -4.490 | 4.463 | 0.0000 | -5.99..-2.99 | 3.96..4.96 |
| 6 | -1.522 | 4.460 | 0.0000 | -3.02..-0.02 | 3.96..4.96 |
| 7 | 1.419 | 4.459 | 0.0000 | -0.08..2.92 | 3.96..4.96 |
| 8 | 4.378 | 4.465 | 0.0000 | 2.88..5.88 | 3.97..4.97 |
| 9 | -5.557 | -0.485 | 1.5694 | -6.06..-5.06 | -1.98..1.02 |
| 10 | -5.542 | 2.469 | 1.5726 | -6.04..-5.04 | 0.97..3.97 |
| 11 | 5.370 | -0.502 | 1.5694 | 4.87..5.87 | -2.00..1.00 |
| 12 | 5.373 | 2.476 | 1.5694 | 4.87..5.87 | 0.98..3.98 |
"""

OBS_LVL1 = """
| obj | type | cx | cy | yaw | footprint x | footprint y | note |
|---|---|---|---|---|---|---|---|
| cyl | CYL | -2.033 | 0.011 | 0.000 | -2.31..-1.75 | -0.27..0.29 |  |
| cyl_0 | CYL | 0.341 | 2.316 | 0.000 | 0.06..0.62 | 2.04..2.60 |  |
| cyl_1 | CYL | 2.186 | -0.188 | 0.000 | 1.91..2.47 | -0.47..0.09 |  |
"""

OBS_LVL2 = """
| obj | type | cx | cy | yaw | footprint x | footprint y | note |
|---|---|---|---|---|---|---|---|
| cyl | CYL | -2.033 | 0.011 | 0.000 | -2.31..-1.75 | -0.27..0.29 |  |
| cyl_0 | CYL | 2.279 | 2.261 | 0.000 | 2.00..2.56 | 1.98..2.54 |  |
| cyl_1 | CYL | 2.186 | -0.188 | 0.000 | 1.91..2.47 | -0.47..0.09 |  |
| cyl_0c | CYL | -2.995 | 2.359 | 0.000 | -3.27..-2.72 | 2.08..2.64 |  |
"""

OBS_LVL3 = """
| obj | type | cx | cy | yaw | footprint x | footprint y | note |
|---|---|---|---|---|---|---|---|
| cyl_0 | CYL | 0.499 | 2.758 | 0.000 | 0.22..0.78 | 2.48..3.04 |  |
| cyl_0c | CYL | -2.396 | 0.420 | 0.000 | -2.68..-2.12 | 0.14..0.70 |  |
| cyl_0c_0 | CYL | 1.919 | -0.097 | 0.000 | 1.64..2.20 | -0.38..0.18 |  |
"""

WALLS_D = """
| # | cx | cy | yaw (rad) | footprint x | footprint y |
|---|---|---|---|---|---|
| 1 | 1.268 | -5.479 | 0.0000 | -0.23..2.77 | -5.98..-4.98 |
| 2 | 4.255 | -5.477 | 0.0000 | 2.75..5.75 | -5.98..-4.98 |
| 3 | -3.582 | -1.494 | 0.0000 | -5.08..-2.08 | -1.99..-0.99 |
| 4 | -1.185 | -1.485 | 0.0000 | -2.69..0.31 | -1.99..-0.99 |
| 5 | -4.490 | 4.463 | 0.0000 | -5.99..-2.99 | 3.96..4.96 |
| 6 | -1.522 | 4.460 | 0.0000 | -3.02..-0.02 | 3.96..4.96 |
| 7 | 1.419 | 4.459 | 0.0000 | -0.08..2.92 | 3.96..4.96 |
| 8 | 4.378 | 4.465 | 0.0000 | 2.88..5.88 | 3.97..4.97 |
| 9 | -5.557 | -0.485 | 1.5694 | -6.06..-5.06 | -1.98..1.02 |
| 10 | -5.542 | 2.469 | 1.5726 | -6.04..-5.04 | 0.97..3.97 |
| 11 | -0.253 | -4.492 | 1.5694 | -0.75..0.25 | -5.99..-2.99 |
| 12 | -0.232 | -3.011 | 1.5694 | -0.73..0.27 | -4.51..-1.51 |
| 13 | 5.353 | -3.495 | 1.5694 | 4.85..5.85 | -5.00..-2.00 |
| 14 | 5.370 | -0.502 | 1.5694 | 4.87..5.87 | -2.00..1.00 |
| 15 | 5.373 | 2.476 | 1.5694 | 4.87..5.87 | 0.98..3.98 |
"""

OBS_LVL4 = """
| obj | type | cx | cy | yaw | footprint x | footprint y | note |
|---|---|---|---|---|---|---|---|
| cyl | CYL | 2.458 | -0.206 | 0.000 | 2.18..2.74 | -0.48..0.07 |  |
| cyl_0 | CYL | 0.689 | 2.390 | 0.000 | 0.41..0.97 | 2.11..2.67 |  |
| cyl_1 | CYL | 2.210 | -2.840 | 0.000 | 1.93..2.49 | -3.12..-2.56 |  |
| cyl_2 | CYL | -1.843 | 0.740 | 0.000 | -2.12..-1.56 | 0.46..1.02 |  |
| cyl_0c | CYL | -3.106 | 2.661 | 0.000 | -3.39..-2.83 | 2.38..2.94 |  |
"""

OBS_LVL5 = """
| obj | type | cx | cy | yaw | footprint x | footprint y | note |
|---|---|---|---|---|---|---|---|
| cyl | CYL | 1.788 | 2.246 | 0.000 | 1.51..2.07 | 1.97..2.52 |  |
| cyl_0 | CYL | 3.662 | 3.346 | 0.000 | 3.38..3.94 | 3.07..3.63 |  |
| cyl_1 | CYL | 2.210 | -2.840 | 0.000 | 1.93..2.49 | -3.12..-2.56 |  |
| cyl_2 | CYL | -4.000 | -0.088 | 0.000 | -4.28..-3.72 | -0.37..0.19 |  |
| cyl_0c | CYL | -1.484 | 3.276 | 0.000 | -1.76..-1.21 | 3.00..3.56 |  |
"""

OBS_LVL6 = """
| obj | type | cx | cy | yaw | footprint x | footprint y | note |
|---|---|---|---|---|---|---|---|
| cyl | CYL | 3.901 | 3.289 | 0.000 | 3.62..4.18 | 3.01..3.57 |  |
| cyl_0 | CYL | 0.083 | 3.290 | 0.000 | -0.20..0.36 | 3.01..3.57 |  |
| cyl_1 | CYL | 0.730 | -1.692 | 0.000 | 0.45..1.01 | -1.97..-1.41 |  |
| cyl_2 | CYL | -3.425 | -0.184 | 0.000 | -3.70..-3.15 | -0.46..0.09 |  |
| cyl_0c | CYL | -3.608 | 3.271 | 0.000 | -3.89..-3.33 | 2.99..3.55 |  |
"""

WALLS_E = """
| # | cx | cy | yaw (rad) | footprint x | footprint y |
|---|---|---|---|---|---|
| 1 | 0.517 | -4.496 | 0.0000 | -0.98..2.02 | -5.00..-4.00 |
| 2 | 3.507 | -4.495 | 0.0000 | 2.01..5.01 | -5.00..-4.00 |
| 3 | 6.499 | -4.496 | 0.0000 | 5.00..8.00 | -5.00..-4.00 |
| 4 | -5.440 | -1.514 | 0.0000 | -6.94..-3.94 | -2.01..-1.01 |
| 5 | -2.453 | -1.513 | 0.0000 | -3.95..-0.95 | -2.01..-1.01 |
| 6 | 5.104 | -0.523 | 0.0000 | 3.60..6.60 | -1.02..-0.02 |
| 7 | 7.209 | -0.510 | 0.0000 | 5.71..8.71 | -1.01..-0.01 |
| 8 | 2.221 | 2.475 | 0.0000 | 0.72..3.72 | 1.98..2.98 |
| 9 | -4.490 | 4.463 | 0.0000 | -5.99..-2.99 | 3.96..4.96 |
| 10 | -1.522 | 4.460 | 0.0000 | -3.02..-0.02 | 3.96..4.96 |
| 11 | -6.447 | 0.482 | 1.5694 | -6.95..-5.95 | -1.02..1.98 |
| 12 | -6.450 | 3.461 | 1.5726 | -6.95..-5.95 | 1.96..4.96 |
| 13 | -1.467 | -3.492 | 1.5694 | -1.97..-0.97 | -4.99..-1.99 |
| 14 | 0.464 | 3.459 | 1.5694 | -0.04..0.96 | 1.96..4.96 |
| 15 | 3.175 | 0.490 | 1.5694 | 2.68..3.68 | -1.01..1.99 |
| 16 | 8.513 | -3.519 | 1.5694 | 8.01..9.01 | -5.02..-2.02 |
| 17 | 8.505 | -1.490 | 1.5694 | 8.01..9.01 | -2.99..0.01 |
"""

OBS_LVL8 = """
| obj | type | cx | cy | yaw | footprint x | footprint y | note |
|---|---|---|---|---|---|---|---|
| cyl | CYL | 2.941 | 0.447 | 0.000 | 2.66..3.22 | 0.17..0.73 | overlaps a wall |
| cyl_0 | CYL | -4.529 | 2.262 | 0.000 | -4.81..-4.25 | 1.98..2.54 |  |
| cyl_1 | CYL | -2.444 | 0.686 | 0.000 | -2.72..-2.16 | 0.41..0.96 |  |
| cyl_2 | CYL | 2.179 | 2.943 | 0.000 | 1.90..2.46 | 2.66..3.22 | overlaps a wall |
| cyl_0c | CYL | 2.659 | -2.472 | 0.000 | 2.38..2.94 | -2.75..-2.19 |  |
| ojb | JB-S | 0.656 | 0.736 | 0.000 | 0.35..0.96 | -0.19..1.61 |  |
"""

OBS_LVL10 = """
| obj | type | cx | cy | yaw | footprint x | footprint y | note |
|---|---|---|---|---|---|---|---|
| cyl | CYL | 2.941 | 0.447 | 0.000 | 2.66..3.22 | 0.17..0.73 | overlaps a wall |
| cyl_2 | CYL | 2.179 | 2.943 | 0.000 | 1.90..2.46 | 2.66..3.22 | overlaps a wall |
| barrelc | BARREL | 4.185 | -3.376 | -0.386 | 3.67..4.69 | -3.89..-2.87 | movable |
"""

WALLS_CORRIDOR = """
| # | cx | cy | yaw (rad) | footprint x | footprint y |
|---|---|---|---|---|---|
| 1 | 0.769 | -1.881 | 0.0000 | -0.73..2.27 | -2.38..-1.38 |
| 2 | -0.257 | -1.186 | 0.0000 | -1.76..1.24 | -1.69..-0.69 |
| 3 | -2.840 | 2.204 | 0.0000 | -4.34..-1.34 | 1.70..2.70 |
| 4 | 2.991 | 4.705 | 0.0000 | 1.49..4.49 | 4.21..5.21 |
| 5 | 1.985 | 8.695 | 0.0000 | 0.49..3.49 | 8.20..9.20 |
| 6 | -0.825 | 8.755 | 0.0000 | -2.33..0.67 | 8.25..9.25 |
| 7 | -1.877 | 0.284 | -1.5611 | -2.38..-1.38 | -1.22..1.78 |
| 8 | -2.007 | 4.231 | -1.5345 | -2.51..-1.51 | 2.73..5.73 |
| 9 | -2.048 | 7.173 | -1.5701 | -2.55..-1.55 | 5.67..8.67 |
| 10 | 2.223 | 2.679 | -1.5572 | 1.72..2.72 | 1.18..4.18 |
| 11 | 2.293 | -0.274 | -1.5469 | 1.79..2.79 | -1.77..1.23 |
| 12 | 2.527 | 6.651 | -1.6281 | 2.03..3.03 | 5.15..8.15 |
"""

OBS_CORRIDOR = """
| obj | type | cx | cy | yaw | footprint x | footprint y | note |
|---|---|---|---|---|---|---|---|
| cone | CONE | -0.011 | 1.974 | 0.000 | -0.26..0.24 | 1.72..2.22 | movable |
| cone_0 | CONE | 0.011 | 4.977 | 0.000 | -0.24..0.26 | 4.73..5.23 | movable |
"""


# ---------------------------------------------------------------------------------------------
# Parsing and object types
# ---------------------------------------------------------------------------------------------

def rows(table: str) -> list[list[str]]:
    out = []
    for line in table.strip().splitlines()[2:]:  # header and separator
        out.append([c.strip() for c in line.strip().strip("|").split("|")])
    return out


#: Each wall block is lengthened by this much at both ends so that the <= 0.05 m gaps between
#: neighbouring blocks of the world files are closed (MAPS.md: "treat them as closed"); a LiDAR beam
#: would otherwise slip through them.
WALL_EXTENSION = 0.03


def walls(table: str, *, override: dict[int, tuple[float, float]] | None = None) -> list[BoxObstacle]:
    """brick_box_3x1x3 blocks: 3 (local x, plus 2 x WALL_EXTENSION) x 1 (local y) x 3 m, centre z 1.5,
    yaw as in the world."""
    out = []
    for r in rows(table):
        n, cx, cy, yaw = int(r[0]), float(r[1]), float(r[2]), float(r[3])
        if override and n in override:
            cx, cy = override[n]
        out.append(BoxObstacle(name=f"wall_{n}", kind="wall", center=(cx, cy), size=(3.0 + 2 * WALL_EXTENSION, 1.0, 3.0),
                               yaw=yaw))
    return out


def _local(cx: float, cy: float, yaw: float, lx: float, ly: float) -> tuple[float, float]:
    c, s = math.cos(yaw), math.sin(yaw)
    return (round(cx + c * lx - s * ly, 4), round(cy + s * lx + c * ly, 4))


def _stack(name, kind, cx, cy, yaw, offset, layers, movable=False):
    """Boxes standing on the ground, nested: ``layers`` = [(suffix, sx, sy, sz)]."""
    center = _local(cx, cy, yaw, *offset)
    return [BoxObstacle(name=f"{name}/{suffix}", kind=kind, center=center, size=(sx, sy, sz), yaw=yaw, movable=movable)
            for suffix, sx, sy, sz in layers]


def objects(kind: str, name: str, cx: float, cy: float, yaw: float, z: float = 0.0) -> list:
    """The collision approximation of one Gazebo object (see docs/maps.md)."""
    if kind == "BOX1":
        return [BoxObstacle(name=name, kind=kind, center=(cx, cy), size=(1.0, 1.0, 1.0), yaw=yaw)]
    if kind == "JB-L":  # jersey_barrier: 6 primitive boxes -> a stepped profile of 4 nested boxes
        return _stack(name, kind, cx, cy, yaw, (0.0, 0.0), [
            ("body", 4.065, 0.306, 1.143), ("base", 4.065, 0.811, 0.065),
            ("step", 4.065, 0.65, 0.15), ("slope", 4.065, 0.5, 0.30)])
    if kind == "JB-S":  # orange jersey barrier mesh, long axis local y, 1.80 m
        return _stack(name, kind, cx, cy, yaw, (0.0, -0.0305), [
            ("base", 0.58, 1.801, 0.30), ("mid", 0.40, 1.801, 0.60), ("top", 0.21, 1.801, 1.05)])
    if kind == "CYL":
        return [CylinderObstacle(name=name, kind=kind, center=(cx, cy), radius=0.279, height=0.863)]
    if kind == "CONE":  # body radius near the LiDAR height; the 0.07 m base plate is left out
        return [CylinderObstacle(name=name, kind=kind, center=(cx, cy), radius=0.19, height=1.09, movable=True)]
    if kind == "BARREL":  # body r 0.30 up to 1.18 m; flared foot and handle left out
        return [CylinderObstacle(name=name, kind=kind, center=(cx, cy), radius=0.30, height=1.18, movable=True)]
    if kind == "TABLE":  # 4 legs r 0.02 (1.0 m) and the top 1.5 x 0.8 x 0.03 at z 0.985..1.015
        legs = [CylinderObstacle(name=f"{name}/leg_{i}", kind=kind, center=_local(cx, cy, yaw, sx * 0.68, sy * 0.38),
                                 radius=0.02, height=1.0)
                for i, (sx, sy) in enumerate(((1, 1), (-1, 1), (-1, -1), (1, -1)))]
        top = BoxObstacle(name=f"{name}/top", kind=kind, center=(cx, cy), size=(1.5, 0.8, 0.03), yaw=yaw, elevation=0.985)
        return legs + [top]
    if kind == "CAFE":
        return [
            BoxObstacle(name=f"{name}/base", kind=kind, center=(cx, cy), size=(0.56, 0.56, 0.04), yaw=yaw),
            BoxObstacle(name=f"{name}/column", kind=kind, center=(cx, cy), size=(0.042, 0.042, 0.74), yaw=yaw),
            BoxObstacle(name=f"{name}/top", kind=kind, center=(cx, cy), size=(0.913, 0.913, 0.04), yaw=yaw,
                        elevation=0.735),
        ]
    if kind == "MARBLE":  # mesh: legs near (+-0.95, 0.45) and (+-0.95, -0.79) (size assumed r 0.05), top
        legs = [CylinderObstacle(name=f"{name}/leg_{i}", kind=kind, center=_local(cx, cy, yaw, lx, ly),
                                 radius=0.05, height=0.80)
                for i, (lx, ly) in enumerate(((0.95, 0.45), (-0.95, 0.45), (-0.95, -0.79), (0.95, -0.79)))]
        top = BoxObstacle(name=f"{name}/top", kind=kind, center=_local(cx, cy, yaw, 0.0, -0.1225),
                          size=(2.612, 1.903, 0.165), yaw=yaw, elevation=0.80)
        return legs + [top]
    if kind == "LAMP":  # the pole only (the arm is ~9 m up); the model's z offset lowers its top
        return [BoxObstacle(name=name, kind=kind, center=_local(cx, cy, yaw, 0.0, 0.0175), size=(0.176, 0.175, round(8.5 + z, 3)),
                            yaw=yaw)]
    if kind == "POSTBOX":
        return [BoxObstacle(name=name, kind=kind, center=(cx, cy), size=(0.59, 0.61, 1.52), yaw=yaw)]
    if kind == "HYDRANT":  # trunk radius (0.10-0.16); the bbox radius is 0.21
        return [CylinderObstacle(name=name, kind=kind, center=(cx, cy), radius=0.16, height=0.93)]
    if kind == "MAILBOX":  # the post, to the top of the box (one movable body)
        return [BoxObstacle(name=name, kind=kind, center=(cx, cy), size=(0.044, 0.044, 1.07), yaw=yaw, movable=True)]
    raise ValueError(f"unknown object type {kind!r}")


def obstacles(table: str) -> list:
    out = []
    for r in rows(table):
        name, kind, cx, cy, yaw, note = r[0], r[1], float(r[2]), float(r[3]), float(r[4]), r[7]
        if "overlaps a wall" in note:  # embedded in a wall block (MAPS.md: can be dropped)
            continue
        z = float(note.split("z=")[1]) if "z=" in note else 0.0
        out.extend(objects(kind, name, cx, cy, yaw, z if kind == "LAMP" else 0.0))
    return out


def rect(x0, x1, y0, y1) -> Region:
    return Region(x=(x0, x1), y=(y0, y1))


def point(x, y) -> tuple[Region]:
    return (Region(x=(x, x), y=(y, y)),)


def peds(factor: float, groups: list[tuple], *, spread: float = 0.1) -> list[PedestrianGroup]:
    """pedsim clusters -> groups; speeds N(1.34, 0.26) and relaxation time 0.5 s of pedsim time
    converted to simulation time with simulation_factor (pedsim time = factor x sim time)."""
    out = []
    for g in groups:
        name, n, start, route = g[:4]
        sp = g[4] if len(g) > 4 else spread
        out.append(PedestrianGroup(
            name=name, start=start, spread=(sp, sp), count=n, waypoints=tuple(route), waypoint_radius=1.0,
            route="cycle", speed_mean=round(1.34 * factor, 4), speed_std=round(0.26 * factor, 4),
            relaxation_time=round(0.5 / factor, 4)))
    return out


# ---------------------------------------------------------------------------------------------
# The maps
# ---------------------------------------------------------------------------------------------

B_SMALL = ((-3.00, 2.99), (-2.00, 2.01))
B_BIG = ((-6.02, 6.00), (-5.00, 4.99))
B_V = ((-10.94, 24.83), (-6.50, 5.49))
B_C = ((-5.04, 4.87), (-1.98, 3.96))
B_D = ((-5.04, 4.87), (-4.98, 3.96))
B_E = ((-5.95, 8.01), (-4.00, 3.96))
AVOID_NOTE = ("Pedestrians avoid walls here; the authors' pedestrians walked through them "
              "(pedestrians_avoid_walls=false reproduces that).")


def build() -> list[MapSpec]:
    maps = []
    wa, wb = walls(WALLS_A), walls(WALLS_B)
    wb2 = walls(WALLS_B, override={16: (6.502, 4.487)})
    maps.append(MapSpec(
        name="t0s", description="T0(S) training_garden_static_0: 6 x 4 m room, two 1 m cubes.",
        walls=wa, obstacles=obstacles(OBS_T0S), bounds=B_SMALL,
        start_regions=(rect(-0.5, 0.5, -0.5, 0.5), rect(1.5, 2.5, 0.5, 1.5), rect(-2.5, -1.0, 1.0, 1.5),
                       rect(-2.5, 0.5, -1.5, -1.0))))
    c = {"c0": (0, 0), "c1": (0, 1.5), "c2": (0, -1.5), "c3": (2.5, 1.5), "c4": (-2.5, 1.5), "c5": (-2.5, -1.5),
         "c6": (2.5, -1.5)}
    maps.append(MapSpec(
        name="t0d", description="T0(D) training_garden_dynamic_0: the empty 6 x 4 m room, 2 pedestrians. " + AVOID_NOTE,
        walls=wa, bounds=B_SMALL, start_regions=(rect(2.0, 2.5, -0.5, 0.5), rect(-2.5, -2.0, -0.5, 0.5)),
        pedestrian_time_factor=0.2,
        pedestrians=tuple(peds(0.2, [
            ("A", 1, (2.0, -1.0), [c[k] for k in ("c6", "c2", "c1", "c4", "c1", "c2")]),
            ("B", 1, (2.0, 1.0), [c[k] for k in ("c3", "c0", "c5", "c1")]),
        ]))))
    big_t1 = (rect(-1.5, 0.5, 0, 2), rect(1.0, 5.5, 4.0, 4.5), rect(-5.5, -3.0, 4.0, 4.5), rect(4.0, 5.5, -4.5, -3.0),
              rect(-5.5, -4.5, -4.5, -3.5))
    maps.append(MapSpec(
        name="t1s", description="T1(S) training_garden_static_1: 12 x 10 m room, 4 jersey barriers, 13 cones.",
        walls=wb, obstacles=obstacles(OBS_T1S), bounds=B_BIG, start_regions=big_t1))
    r = {"r1s": (4, 2), "r1e": (-4, 2), "r2s": (4, 3), "r2e": (-4, 3), "r3s": (1, 0), "r3e": (1, -4), "r4s": (1, 1),
         "r4e": (-2, 3), "r5s": (-4, -4), "r5e": (-4, 4)}
    maps.append(MapSpec(
        name="t1d", description="T1(D) training_garden_dynamic_1: the empty 12 x 10 m room, 13 pedestrians on 5 "
                                "back-and-forth lines. " + AVOID_NOTE,
        walls=wb, bounds=B_BIG, pedestrian_time_factor=0.3,
        start_regions=(rect(-2.0, -0.5, -4.0, 0.0), rect(4.5, 5.5, 3.5, 4.5), rect(-5.5, -4.5, 4.0, 4.5),
                       rect(3.0, 5.0, -4.0, -1.0), rect(-5.5, -4.5, -4.5, -4.0)),
        pedestrians=tuple(peds(0.3, [
            ("G1", 3, (4, 2), [r["r1e"], r["r1s"]]),
            ("G2", 2, (4, 3), [r["r2e"], r["r2s"]]),
            ("G3", 3, (1, 0), [r["r3s"], r["r3e"]]),
            ("G4", 2, (1, 1), [r["r4s"], r["r4e"]]),
            ("G5", 2, (-4, -4), [r["r5s"], r["r5e"]]),
            ("G6", 1, (-4, -4), [r["r5s"], r["r5e"]]),
        ]))))
    t = {"t1": (-2, 3.5), "t2": (4, 4), "t3": (4.5, -0.5), "q1": (-4, -4), "q2": (-4, 2), "q3": (2, 0), "q4": (2, -4)}
    maps.append(MapSpec(
        name="t2d", description="T2(D) training_garden_dynamic_2: 12 x 10 m room, 6 small jersey barriers, 8 "
                                "cylinders, 6 pedestrians on a triangle and a quadrilateral loop. " + AVOID_NOTE,
        walls=wb2, obstacles=obstacles(OBS_T2D), bounds=B_BIG, pedestrian_time_factor=0.3,
        start_regions=(rect(4.5, 5.5, 3.5, 4.5), rect(-5.5, -3.5, 3.0, 4.5), rect(3.0, 5.0, -4.5, -2.0),
                       rect(-5.5, -5.0, -4.5, -2.0), rect(-2.0, 0.5, -0.5, 0.0)),
        pedestrians=tuple(peds(0.3, [
            ("1", 1, (-1, 3.5), [t["t2"], t["t3"], t["t1"]]),
            ("2", 1, (4, 4), [t["t3"], t["t1"], t["t2"]]),
            ("3", 1, (5, 0), [t["t1"], t["t2"], t["t3"]]),
            ("4", 1, (-4, -4), [t["q2"], t["q3"], t["q4"], t["q1"]]),
            ("5", 1, (-4, 2), [t["q3"], t["q4"], t["q1"], t["q2"]]),
            ("6", 1, (2, 0), [t["q4"], t["q1"], t["q2"], t["q3"]]),
        ]))))

    # validation world: five scenarios M1..M5 (all walls and furniture; each its own pedestrians)
    wv, ov = walls(WALLS_V), obstacles(OBS_V)
    scen = [
        ("m1", "M1 validation (overtaking): corridor O, 2 agents weaving +x ahead of the robot.", (-0.25, 0.0), 0.0,
         (5.5, 0.0), [("overtaking", 2, (0.75, 0.0), [(1, 0), (1.5, 1), (2, -1), (2.5, 1), (3, -1), (3.5, 1), (4, -1),
                                                     (4.5, 1), (5.75, 0)], 0.01)]),
        ("m2", "M2 validation_passing: corridor P, 1 agent walking towards the robot and back.", (0.0, -4.0), 0.0,
         (5.5, -4.0), [("passing", 1, (5.75, -4.0), [(5.75, -4), (0, -4)])]),
        ("m3", "M3 validation_crossing: cross X, 2 agents crossing the corridor at x = -7.5 in anti-phase.",
         (-4.0, 0.0), 3.1415, (-9.5, 0.0),
         [("crossing_s", 1, (-7.5, -2.0), [(-7.5, -2), (-7.5, 2)]), ("crossing_n", 1, (-7.5, 2.0), [(-7.5, 2), (-7.5, -2)])]),
        ("m4", "M4 museum_static: furnished room A, no agents.", (8.0, 5.0), -0.785, (14.0, -5.0), []),
        ("m5", "M5 museum_static_and_dynamic: furnished room B, 6 agents on one back-and-forth line x = 20.",
         (17.0, 5.0), -0.785, (24.0, -6.0), [("museum", 6, (20.0, -3.0), [(20, -3), (20, 4)])]),
    ]
    for name, desc, start, yaw, goal, groups in scen:
        maps.append(MapSpec(
            name=name, description=desc + " Whole validation world (56 walls, rooms A and B furnished). "
                                          + (AVOID_NOTE if groups else ""),
            walls=wv, obstacles=ov, bounds=B_V, start_regions=point(*start), goal_regions=point(*goal), start_yaw=yaw,
            pedestrian_time_factor=0.15, pedestrians=tuple(peds(0.15, groups))))

    # testing_lvl_1..10 (ICRA22 test set)
    wc, wd, we = walls(WALLS_C), walls(WALLS_D), walls(WALLS_E)
    lv = {
        1: (wc, B_C, OBS_LVL1, []),
        2: (wc, B_C, OBS_LVL2, [("A", (-1, 2.1), [(-1, 2), (-1, -1), (-4, 0), (-3, 1)]),
                                ("B", (0, 3.1), [(0, 3), (1, 1), (4, 1), (4, -1), (1, -1)])]),
        3: (wc, B_C, OBS_LVL3, [("A", (2, 2.1), [(2, 2), (4, 0), (1, -1)]), ("B", (-2, 3.1), [(-2, 3), (0, 2), (0, -1)]),
                                ("C", (-4, 2.1), [(-4, 2), (-3, -1)])]),
        4: (wd, B_D, OBS_LVL4, []),
        5: (wd, B_D, OBS_LVL5, [("A", (-3, 2.1), [(-3, 2), (2, 0), (1, -1), (2, 0)]), ("B", (3, 1.1), [(3, 1), (3, -2)])]),
        6: (wd, B_D, OBS_LVL6, [("A", (1, 0.1), [(1, 0), (4, -1)]), ("B", (1, 3.1), [(1, 3), (0, 1), (4, 2)]),
                                ("C", (-1, 3.1), [(-1, 3), (-3, 0)])]),
        7: (wd, B_D, None, [("A", (-3, 3.1), [(-3, 3), (-1, 3), (-1, 0), (-4, 0)]), ("B", (0, 3.1), [(0, 3), (0, -1)]),
                            ("C", (4, 3.1), [(4, 3), (4, 0), (1, 0)]), ("D", (1, -4.1), [(1, -4), (3, -1), (1, 0)])]),
        8: (we, B_E, OBS_LVL8, []),
        9: (we, B_E, None, [("A", (-5, 0.1), [(-5, 0), (-1, 3), (-2, 0)]),
                            ("B", (0, -1.1), [(0, -1), (2, -3), (4, -3), (2, -3), (2, 1)])]),
        10: (we, B_E, OBS_LVL10, [("A", (5, -2.1), [(5, -2), (1, -2), (1, 1), (-2, 2), (1, 1), (1, -2)]),
                                  ("B", (-4, 0.1), [(-4, 0), (0, 0), (0, -3), (3, -3), (0, -3), (0, 0)]),
                                  ("C", (-1, 3.1), [(-1, 3), (-5, 2), (-3, 0)])]),
    }
    room = {1: "W-C room 9.9 x 5.9 m", 4: "W-D L-shaped room", 8: "W-E three-part room"}
    for n, (w, b, obs_table, groups) in lv.items():
        if n <= 3:
            start, yaw, goal, rm = (4.0, 3.0), 0.0, (-4.0, -1.0), room[1]
        elif n <= 7:
            start, yaw, goal, rm = ((1.0, 3.0), -2.7925, (-4.0, 2.0), room[4]) if n == 7 else ((4.0, -4.0), 0.0, (-4.0, 2.0), room[4])
        else:
            start, yaw, goal, rm = (7.0, -3.0), 0.0, (-4.0, 3.0), room[8]
        obs = obstacles(obs_table) if obs_table else []
        desc = f"testing_lvl_{n} (ICRA22 test world): {rm}, {len(obs)} obstacle parts, {len(groups)} pedestrians."
        if n in (8, 9, 10):
            desc += " The two cylinders embedded in walls 15 and 8 are dropped."
        maps.append(MapSpec(
            name=f"testing_lvl_{n}", description=desc + (" " + AVOID_NOTE if groups else ""),
            walls=w, obstacles=obs, bounds=b, start_regions=point(*start), goal_regions=point(*goal), start_yaw=yaw,
            pedestrian_time_factor=0.2 if groups else 1.0,
            pedestrians=tuple(peds(0.2, [(g[0], 1, g[1], g[2]) for g in groups]))))
    return maps


# Object types whose collision approximation is deliberately smaller than the MAPS.md footprint
# (see docs/maps.md): cone base plate, barrel foot, hydrant bbox, mailbox box are left out.
APPROXIMATED = {"CONE", "BARREL", "HYDRANT", "MAILBOX"}


def verify_footprints(tol: float = 0.02) -> list[str]:
    """Compare the footprint of every wall and object we build with the MAPS.md footprint columns."""
    def rng(text: str) -> tuple[float, float]:
        a, b = text.split("..")
        return float(a), float(b)

    problems = []
    g = globals()
    for key in sorted(k for k in g if k.startswith(("WALLS_", "OBS_")) and not k.endswith("CORRIDOR")):
        table = g[key]
        for r in rows(table):
            if key.startswith("WALLS_"):
                parts, fx, fy = walls("\n".join(table.strip().splitlines()[:2] + ["|" + "|".join(r) + "|"])), r[4], r[5]
            else:
                if "overlaps a wall" in r[7] or r[1] in APPROXIMATED:
                    continue
                parts, fx, fy = objects(r[1], r[0], float(r[2]), float(r[3]), float(r[4])), r[5], r[6]
            bs = [p.footprint_bounds() for p in parts]
            ours = (min(b[0][0] for b in bs), max(b[0][1] for b in bs), min(b[1][0] for b in bs), max(b[1][1] for b in bs))
            ref = rng(fx) + rng(fy)
            err = max(abs(a - b) for a, b in zip(ours, ref))
            if err > tol + (WALL_EXTENSION if key.startswith("WALLS_") else 0.0):
                problems.append(f"{key} {r[0]}: footprint {ours} vs MAPS.md {ref} (error {err:.3f} m)")
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="configs/map", help="output folder")
    parser.add_argument("--check", action="store_true", help="compare with the files instead of writing")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    problems = verify_footprints()
    for line in problems:
        print(f"footprint mismatch: {line}")
    bad = len(problems)
    for spec in build():
        text = "# Generated by tentarl/sim/make_maps.py from the tables of MAPS.md; see docs/maps.md.\n"
        text += yaml.safe_dump(spec.to_dict(), sort_keys=False, default_flow_style=None, width=120)
        assert map_from_dict(yaml.safe_load(text), source=spec.name) == spec
        path = out / f"{spec.name}.yaml"
        if args.check:
            if not path.is_file() or path.read_text() != text:
                print(f"differs: {path}")
                bad += 1
        else:
            path.write_text(text)
            print(f"wrote {path}: {len(spec.walls)} walls, {len(spec.obstacles)} obstacle parts, "
                  f"{spec.num_pedestrians} pedestrians")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
