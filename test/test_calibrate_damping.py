"""``calibrate.damping``: the suspension roll damping of a truck that differs from its file.

The truck (``bag.synth``, the coupled model with its slosh, IMU noise and bias) has its
cornering stiffnesses off as in ``test_calibrate_cornering`` and its suspension damping 1.5
times the configured; the cornering fit comes first, the damping is fitted on top of it.
Tolerances: within 5 % and inside the reported 95 % interval, which must carry the yaw fit's
own uncertainty (with the yaw plane's parameters taken as exact the interval was ±1.7 % and
missed the truth by 0.3 %).
"""

from __future__ import annotations

import numpy as np
import pytest
from test_calibrate_cornering import _synth

from tank_slosh_ros.bag.topics import InputTopics
from tank_slosh_ros.bag.typestore import load_typestore
from tank_slosh_ros.calibrate import read_drive
from tank_slosh_ros.calibrate.cornering import estimate_cornering
from tank_slosh_ros.calibrate.damping import estimate_roll_damping
from tank_slosh_ros.config import config_from_parameters, load_config, shipped_config
from tank_slosh_ros.estimator import Estimator

DAMPING = 1.5


def test_roll_damping_recovered_within_5_percent_inside_its_interval(tmp_path):
    configured = load_config(shipped_config('tank_semitrailer.yaml'))
    params = dict(configured.params)
    params['axles.cornering_stiffness'] = [
        c * s for c, s in zip(params['axles.cornering_stiffness'], (0.75, 1.3, 1.0),
                              strict=True)]
    params['axles.suspension_damping'] = [c * DAMPING for c in params['axles.suspension_damping']]
    truck = config_from_parameters(params, 'the truck')
    drives = [read_drive(p, typestore=load_typestore(), inputs=InputTopics())
              for p in _synth(tmp_path, truck)]
    observer = Estimator(configured).observer
    cornering = estimate_cornering(drives, yaw=observer.yaw, rate_index=observer.rate_index,
                                   rotation=np.eye(3))
    est = estimate_roll_damping(drives, cornering=cornering,
                                vehicle=configured.require_vehicle(), tank=configured.tank,
                                rotation=np.eye(3))
    assert est.value == pytest.approx(DAMPING, rel=0.05), est       # 1.445 seen
    assert est.low <= DAMPING <= est.high, est
    assert est.windows == 3
