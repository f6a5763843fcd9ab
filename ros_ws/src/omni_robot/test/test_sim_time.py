"""read_clock_ns: a clock's reading without rclpy's Time, simulated time included."""

from rclpy.clock import Clock, ClockType, ROSClock
from rclpy.time import Time

from omni_robot.sim_time import read_clock_ns


def test_read_clock_ns_reads_what_now_reads():
    for clock in (Clock(clock_type=ClockType.STEADY_TIME), ROSClock()):
        before = clock.now().nanoseconds
        reading = read_clock_ns(clock)
        after = clock.now().nanoseconds
        assert isinstance(reading, int) and before <= reading <= after


def test_read_clock_ns_follows_simulated_time():
    clock = ROSClock()
    clock._set_ros_time_is_active(True)
    assert read_clock_ns(clock) == clock.now().nanoseconds == 0  # before the first /clock
    clock.set_ros_time_override(Time(seconds=12, nanoseconds=345, clock_type=ClockType.ROS_TIME))
    assert read_clock_ns(clock) == clock.now().nanoseconds == 12_000_000_345
