"""Operating procedures shared by every client (ground station, ``simulate``, the report).

``DEFAULT_CALIBRATION_S``: how long the gyro null is averaged at rest before a move. The paper
gives no figure. The null's residual error is the white noise averaged over the calibration,
std ``N / sqrt(2 T)`` (one-sided density N); during a run of length t it integrates into a
lateral offset against which the run's own angle random walk competes: the ratio of the two
parts of the offset is ``sqrt(3 t / (4 T))`` (see groundstation.experiments.straight's
expectations). For the paper's headline run (10 m at 0.48 m/s, t = 21 s) the calibration's part
equals the run's own at T = 16 s; at 10 s it is 1.25 times it, at 2 s 2.8 times. 10 s is the
choice: the calibration no longer dominates the error, and each further halving of its part
would cost four times the wait. The report shows the deviation against 1, 2, 5, 10 and 30 s.
(Before issue 15 ``simulate`` used 2 s and ``groundstation run`` 1 s, so the same seed gave two
different runs.)
"""

from __future__ import annotations

DEFAULT_CALIBRATION_S = 10.0
