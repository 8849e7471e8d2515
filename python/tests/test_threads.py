"""Long calls release the interpreter: other Python threads run while the library works."""

import threading
import time

import downlink


def _long_enough_chain(hmm, seconds):
    """Smallest doubling of T whose selection takes at least `seconds` on this machine.

    A fixed size is too quick on a fast machine to show anything (CI once ran T = 1,500 in 27 ms),
    so the workload is calibrated here rather than assumed.
    """
    length = 1000
    while True:
        _, obs = hmm.sample(length, seed=1)
        start = time.perf_counter()
        downlink.select(hmm, obs=obs, budget=length // 10)
        if time.perf_counter() - start >= seconds or length >= 64000:
            return obs
        length *= 2


def test_select_releases_the_interpreter():
    hmm = downlink.Hmm.symmetric(3, 0.95, 0.8)
    obs = _long_enough_chain(hmm, 0.15)
    span = {}

    def work():
        span["start"] = time.perf_counter()
        downlink.select(hmm, obs=obs, budget=len(obs) // 10)
        span["end"] = time.perf_counter()

    worker = threading.Thread(target=work)
    ticks = []
    worker.start()
    while worker.is_alive():
        ticks.append(time.perf_counter())
    worker.join()
    # Python ran in this thread during the call (a held interpreter would allow none).
    inside = [t for t in ticks if span["start"] + 0.01 < t < span["end"] - 0.01]
    assert span["end"] - span["start"] > 0.05
    assert len(inside) > 100
