"""Throttled warnings on the paths a node takes per message.

rclpy's ``logger.warning(text, throttle_duration_sec=T)`` identifies its caller's frame on
every call, logged or not: about 170 us on the development machine (2026-12-17), more than
taking the message. In the first seconds of a 25-robot run every stream's first messages are
gated while the plausibility gates acquire them, and those calls were 12 % of two containers'
samples (py-spy), when the robots missed most ticks. :class:`WarningThrottle` decides first
and calls the logger only for the warnings it lets through.
"""

import time


class WarningThrottle:
    """At most one warning per ``period_s`` for each call site, as rclpy's throttle.

    Parameters
    ----------
    logger : rclpy.impl.rcutils_logger.RcutilsLogger
        The node's logger.
    clock : callable, optional
        Seconds of a monotonic clock (default :func:`time.monotonic`).
    """

    def __init__(self, logger, clock=time.monotonic):
        self.logger = logger
        self.clock = clock
        self.last_s = {}

    def warning(self, site, period_s, text):
        """Log ``text`` as a warning unless ``site`` logged one less than ``period_s`` ago.

        Returns
        -------
        bool
            Whether it was logged.
        """
        now_s = self.clock()
        last_s = self.last_s.get(site)
        if last_s is not None and now_s - last_s < period_s:
            return False
        self.last_s[site] = now_s
        self.logger.warning(text)
        return True
