"""Fall causes: the first thing that went wrong, and the way the robot went."""

import math
from dataclasses import dataclass

from hubowalk.falls import direction, fall_cause


@dataclass(frozen=True)
class E:
    t: float
    kind: str
    step: int
    detail: str = ""


def test_direction_follows_the_torsos_tilt():
    # pitch > 0 is nose down (about +y), roll > 0 tips the head to -y (the right)
    assert direction(0.0, math.radians(-40)) == "pitched back"
    assert direction(0.0, math.radians(40)) == "pitched forward"
    assert direction(math.radians(40), 0.1) == "rolled right"
    assert direction(math.radians(-40), 0.1) == "rolled left"


def test_the_first_event_before_the_fall_names_its_cause():
    events = [E(1.0, "start", -1), E(2.0, "early_touch_down", 3), E(3.5, "landing_hold_start", 5),
              E(4.5, "landing_hold_timeout", 5)]
    c = fall_cause(events, 4.8, 0.0, -0.7)
    assert c.key == "bump landing"
    assert c.text == "pitched back after a landing on a bump at step 3"


def test_a_timeout_outranks_the_hold_it_ends_and_old_events_do_not_count():
    events = [E(0.5, "early_touch_down", 1), E(5.0, "landing_hold_start", 6),
              E(6.0, "landing_hold_timeout", 6)]
    c = fall_cause(events, 6.2, 0.7, 0.0)
    assert c.key == "hold timeout" and c.direction == "rolled right"
    assert c.text == "rolled right after a landing hold timed out at step 6"


def test_a_trip_reads_as_one_and_no_event_leaves_the_direction():
    c = fall_cause([E(3.0, "swing_contact", 7)], 3.4, 0.0, 0.7)
    assert c.key == "trip"
    assert c.text == ("tripped: the swing foot hit the ground or a bump at step 7, then "
                      "pitched forward")
    assert fall_cause([E(1.0, "start", -1)], 9.0, -0.7, 0.0).key == "rolled left"
