"""stamo.PlanClient against a `stamo serve --test-backend test` it starts on loopback."""
import os
import subprocess

import numpy as np
import pytest

DOMAIN = 57  # this test's own DDS domain ids: 57 (with a service) and 59 (none)
NO_SERVICE_DOMAIN = 59
LOOPBACK = ('<CycloneDDS><Domain id="any"><General><Interfaces><NetworkInterface address="127.0.0.1"/>'
            '</Interfaces></General><Discovery><MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>'
            '<LeaseDuration>1s</LeaseDuration></Discovery><Internal><SPDPResponseMaxDelay>20ms'
            '</SPDPResponseMaxDelay></Internal></Domain></CycloneDDS>')


@pytest.fixture(scope="module")
def server():
    stamo_bin = os.environ.get("STAMO_BIN")
    if not stamo_bin:
        pytest.skip("STAMO_BIN (the stamo program) is not set; run through ctest")
    os.environ["CYCLONEDDS_URI"] = LOOPBACK  # before this process creates a participant
    p = subprocess.Popen([stamo_bin, "serve", "--test-backend", "test", "--domain", str(DOMAIN)],
                         env=dict(os.environ), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    yield p
    p.terminate()
    try:
        p.wait(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()


@pytest.fixture(scope="module")
def client(stamo, server):
    c = stamo.PlanClient(domain=DOMAIN, timeout_ms=10000)
    if not c.wait_for_service(20000):
        server.kill()
        pytest.fail("no service matched: " + server.stderr.read().decode(errors="replace")[-2000:])
    return c


def images():
    rng = np.random.default_rng(0)
    return (rng.integers(0, 256, (64, 64, 3), dtype=np.uint8), rng.integers(0, 256, (64, 64, 3), dtype=np.uint8))


def test_plan_over_dds_gives_actions_and_waypoints(client):
    r = client.plan("test", *images())
    assert r.status == "ok" and r.ok, r.message
    assert r.actions.ndim == 2 and r.actions.shape[1] == 2 and r.actions.shape[0] > 0
    assert r.result.chunk == 4 and r.actions.shape[0] % 4 == 0
    k = r.actions.shape[0] // 4
    assert r.result.waypoints.shape == (k + 1, 2, 8)
    assert r.round_trip_ms > 0 and r.service_id


def test_same_request_same_plan_and_options_reach_the_service(client):
    a = client.plan("test", *images(), max_waypoints=2)
    b = client.plan("test", *images(), max_waypoints=2)
    np.testing.assert_array_equal(a.actions, b.actions)
    assert a.actions.shape[0] == 2 * 4


def test_no_waypoints_when_not_asked(client):
    r = client.plan("test", *images(), return_waypoints=False)
    assert r.ok and r.result.waypoints.shape[0] == 0


def test_unknown_model_is_a_status_with_the_service_message(client):
    r = client.plan("no-such-model", *images())
    assert r.status == "invalid_request" and not r.ok
    assert "no-such-model" in r.message


def test_unknown_path_planner_is_the_invalid_request_the_service_gives(client):
    r = client.plan("test", *images(), path_planner="astar")
    assert r.status == "invalid_request" and not r.ok
    assert "unknown path planner 'astar'" in r.message


def test_bad_image_type_raises_value_error(client):
    with pytest.raises(ValueError, match="start: expected an H x W x 3 uint8 numpy array or PNG/JPEG bytes"):
        client.plan("test", [1, 2, 3], images()[1])


def test_bad_timeout_raises_value_error(stamo):
    with pytest.raises(ValueError, match="timeout_ms must be in"):
        stamo.PlanClient(domain=DOMAIN, timeout_ms=0)


def test_no_service_is_a_timeout_status_and_other_threads_run_meanwhile(stamo):
    """The GIL is released while plan() waits: the main thread keeps running during the wait."""
    import threading
    import time
    os.environ["CYCLONEDDS_URI"] = LOOPBACK
    lonely = stamo.PlanClient(domain=NO_SERVICE_DOMAIN, timeout_ms=1500)  # no service on this domain
    window, out = [], []

    def ask():
        window.append(time.monotonic())
        out.append(lonely.plan("test", *images()))
        window.append(time.monotonic())

    t = threading.Thread(target=ask)
    ticks = []
    t.start()
    while t.is_alive():
        ticks.append(time.monotonic())
        time.sleep(0.01)
    t.join()
    assert out[0].status == "timeout" and not out[0].ok
    inside = [x for x in ticks if window[0] < x < window[1]]
    # Held GIL: the main thread could only run at the edges of the 1.5 s wait.
    assert inside and inside[-1] - inside[0] > 0.5 * (window[1] - window[0])
