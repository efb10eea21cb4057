"""A 3-D road's terms as the kernels read them: one (RD_ROWS, n) float64 array, per vertex
(`racingline.road.Road.rows` fills it; an empty array is a flat road, the kernels' flat code
path bit for bit). docs/model.md, "A 3-D road", derives them.
"""

from __future__ import annotations

import numpy as np

#: rows of a 3-D road's kernel array (`racingline.road.Road.rows`), at each vertex: the load
#: per unit mass normal to the road from gravity, g cos(slope) cos(bank) (GN), and per v^2
#: from the path's vertical curvature kappa_v cos(bank) (KV); the lateral force per unit mass
#: gravity asks of the tyres, g cos(slope) sin(bank) (GY); gravity along the path,
#: g sin(slope) (GT); the shares of the horizontal curvature's acceleration across the road,
#: cos^2(slope) cos(bank) (C), and against its normal, cos^2(slope) sin(bank) (S); the vertical
#: curvature's across it, kappa_v sin(bank) (E); the path's length per ground length (SEC)
RD_GN, RD_KV, RD_GY, RD_GT, RD_C, RD_S, RD_E, RD_SEC = range(8)
RD_ROWS = 8
#: the kernels' road argument for a flat road: none
FLAT_ROAD = np.zeros((0, 0))
