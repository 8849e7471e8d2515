"""Long calls stop on Ctrl-C: the library works in another thread while the calling thread
checks for signals every 50 ms, so a KeyboardInterrupt ends the call at once."""

import _thread
import threading
import time

import pytest

import downlink


def interrupted_after(delay, call):
    """Runs `call` with a KeyboardInterrupt raised in this thread `delay` seconds in (as Ctrl-C
    does); returns the seconds from the interrupt to the exception."""
    fired = {}

    def fire():
        fired["at"] = time.perf_counter()
        _thread.interrupt_main()

    timer = threading.Timer(delay, fire)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            call()
        caught = time.perf_counter()
    finally:
        timer.cancel()
    return caught - fired["at"]


def long_select():
    # The exact route on 20,000 images of 3 states: several seconds of work.
    hmm = downlink.Hmm.symmetric(3, 0.95, 0.8)
    _, obs = hmm.sample(20_000, seed=1)
    return lambda: downlink.select(hmm, obs=obs, budget=2_000, route="exact")


def test_a_long_select_stops_on_ctrl_c():
    call = long_select()
    start = time.perf_counter()
    latency = interrupted_after(0.3, call)
    assert latency < 1.0, f"{latency:.3f} s from the interrupt to KeyboardInterrupt"
    assert time.perf_counter() - start < 1.5
    # The module works on after an interrupted call.
    hmm = downlink.Hmm.symmetric(2, 0.9, 0.9)
    assert downlink.select(hmm, obs=[0, 0, 0, 0, 1, 1, 1, 1], budget=2).selected.tolist() == [3, 4]


def test_a_long_sweep_stops_on_ctrl_c():
    # 144 cells of 200 trials: a few seconds (the abandoned rest runs on in the background).
    grid = [0.02 + 0.04 * i for i in range(12)]
    latency = interrupted_after(
        0.3, lambda: downlink.sweep(length=60, budget=10, switch=grid, error=grid))
    assert latency < 1.0, f"{latency:.3f} s from the interrupt to KeyboardInterrupt"
