"""The GIL is released during native work: other Python threads run meanwhile."""
import threading

import netmpc
from conftest import TEXTBOOK

SCEN = TEXTBOOK / "within-bounds.toml"
RUNS = 100


def test_campaign_releases_the_gil(fixture_design):
    # The progress callback runs on the campaign's worker threads and needs the GIL: if the
    # calling thread kept it during the campaign, the workers would block forever. The
    # spinning thread can only count while the GIL is free: it advanced while the
    # campaign ran (between its first and its last run).
    counter = [0]
    stop = threading.Event()
    seen = []

    def spin():
        while not stop.is_set():
            counter[0] += 1

    result = {}

    def work():
        result["c"] = netmpc.campaign(fixture_design, SCEN, runs=RUNS, seed=2, threads=1,
                                      progress=lambda k, n: seen.append(counter[0]))

    spinner = threading.Thread(target=spin, daemon=True)
    worker = threading.Thread(target=work, daemon=True)
    spinner.start()
    worker.start()
    worker.join(timeout=300)
    stop.set()
    spinner.join()
    assert not worker.is_alive(), "the campaign did not finish: GIL held by the caller?"
    assert len(result["c"].runs) == RUNS and len(seen) == RUNS
    assert seen[-1] > seen[0], seen
