"""ADAPTIVE's reel-in spoiler law (spoiler.py): the angle term, the airspeed cap, the slew, retraction."""
import math

import pytest
from statefix import glider

from kite_control.control.settings import ControllerSettings
from kite_control.control.spoiler import SpoilerLaw, tether_angle_rad

S = ControllerSettings()


def at_angle(theta_rad, length=200.0, airspeed=30.0, link=True):
    return glider(alt=length * math.cos(theta_rad), airspeed=airspeed, link=link)


def test_tether_angle_from_height_and_cable():
    assert tether_angle_rad(glider(alt=100.0), 200.0) == pytest.approx(math.radians(60.0))
    assert tether_angle_rad(glider(alt=250.0), 200.0) == 0.0      # a height above the cable: overhead


def test_more_spoiler_as_the_glider_nears_the_zenith():
    law = SpoilerLaw(S.spoiler)
    ref = S.spoiler.angle_ref_rad
    assert law.target(at_angle(ref), 200.0) == pytest.approx(S.spoiler.fraction)
    # 0.1 rad nearer the vertical: gain * 0.1 more (0.35 + 3 * 0.1 = 0.65 with the defaults)
    assert law.target(at_angle(ref - 0.1), 200.0) == pytest.approx(S.spoiler.fraction
                                                                   + 0.1 * S.spoiler.gain_per_rad)
    assert law.target(at_angle(ref + 0.2), 200.0) == 0.0                   # far downwind: none (0.35 - 0.6 < 0)
    assert law.target(at_angle(0.0), 200.0) == pytest.approx(1.0)          # overhead: all of it


def test_the_airspeed_caps_the_spoiler_so_the_wing_keeps_its_lift():
    law = SpoilerLaw(S.spoiler)
    lo = S.spoiler.airspeed_min_mps
    assert law.target(at_angle(0.0, airspeed=lo), 200.0) == 0.0
    assert law.target(at_angle(0.0, airspeed=lo + 2.0), 200.0) == pytest.approx(2.0 * S.spoiler.per_mps)


def test_no_spoiler_without_telemetry_or_when_switched_off():
    law = SpoilerLaw(S.spoiler)
    assert law.target(None, 200.0) == 0.0
    assert law.target(at_angle(0.0, link=False), 200.0) == 0.0
    assert SpoilerLaw(S.with_values({'spoiler.fraction': 0.0}).spoiler).target(at_angle(0.0), 200.0) == 0.0


def test_slews_out_and_retracts_at_its_rate():
    law = SpoilerLaw(S.spoiler)
    step = S.spoiler.rate_per_s * 0.02
    g = at_angle(0.0)
    assert law.update(True, g, 200.0, 0.02) == pytest.approx(step)
    for _ in range(500):
        law.update(True, g, 200.0, 0.02)
    assert law.fraction == pytest.approx(1.0)
    assert law.update(False, g, 200.0, 0.02) == pytest.approx(1.0 - step)   # not reeling in: retracts
