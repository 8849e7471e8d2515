"""Long calls release the interpreter: other Python threads run while the library works."""

import threading
import time

import downlink


def test_select_releases_the_interpreter():
    hmm = downlink.Hmm.symmetric(3, 0.95, 0.8)
    _, obs = hmm.sample(1500, seed=1)
    span = {}

    def work():
        span["start"] = time.perf_counter()
        downlink.select(hmm, obs=obs, budget=150)
        span["end"] = time.perf_counter()

    worker = threading.Thread(target=work)
    ticks = []
    worker.start()
    while worker.is_alive():
        ticks.append(time.perf_counter())
    worker.join()
    # Python ran in this thread during the call (a held interpreter would allow none).
    inside = [t for t in ticks if span["start"] + 0.01 < t < span["end"] - 0.01]
    assert span["end"] - span["start"] > 0.03
    assert len(inside) > 100
