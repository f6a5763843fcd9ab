"""WarningThrottle: one warning per period and call site, decided before the logger."""

from omni_robot.log_throttle import WarningThrottle


class Logger:
    def __init__(self):
        self.lines = []

    def warning(self, text):
        self.lines.append(text)


def test_one_warning_per_period_and_site():
    now = [100.0]
    logger = Logger()
    throttle = WarningThrottle(logger, clock=lambda: now[0])
    assert throttle.warning('gated', 2.0, 'a')
    now[0] = 101.9
    assert not throttle.warning('gated', 2.0, 'b')   # within 2 s of 'a': not logged
    assert throttle.warning('rejected', 2.0, 'c')    # another site has its own period
    now[0] = 102.0
    assert throttle.warning('gated', 2.0, 'd')
    assert logger.lines == ['a', 'c', 'd']
