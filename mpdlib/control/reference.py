"""Set-point schedules of the chapter-8 studies (bar, at the edge)."""


def tracking_reference(t, start_bar, low_bar, end_bar, step_bar, every_s):
    """Set point of the tracking study (thesis 8.1, 8.2), bar.

    From ``start_bar`` down to ``low_bar`` in ``-step_bar`` steps every
    ``every_s`` seconds, then up to ``end_bar`` in ``+step_bar`` steps.
    """
    down = int(round((start_bar - low_bar) / step_bar))
    up = int(round((end_bar - low_bar) / step_bar))
    n = int(t // every_s)
    if n <= down:
        return start_bar - n * step_bar
    return low_bar + min(n - down, up) * step_bar
