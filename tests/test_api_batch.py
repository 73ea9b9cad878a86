"""``POST /api/batch`` through the real app: each item is answered exactly as its own route answers it
(the same JSON, the same 422 naming the field and the allowed range, the running app's limits), a
line of JSON each as soon as it is answered; only the model routes a slider step draws from may be
asked, at most eight at once, and the whole batch stays under the body-size limit."""

from __future__ import annotations

import json
import threading

import pytest
from cmp_explorer.api.routes.batch import BATCHABLE, MAX_ITEMS

from tests.conftest import api_client

#: A small request of every route a batch may ask for.
BODIES = {
    "/api/torques": {"process": {"pad_speed": 1.5}},
    "/api/simulate": {"simulation": {"duration": 10.0, "dt": 0.05}},
    "/api/conditioning": {"window": {"points": 40, "coverage": False, "exact": False}},
    "/api/kinematics": {"field": {"grid": 11}},
    "/api/friction": {"curve": {"points": 20}},
    "/api/integrals/map": {"grid": {"pad_speed_count": 8, "carrier_speed_count": 8}},
    "/api/pattern": {},
    "/api/sensitivity": {"sensitivity": {"method": "local", "outputs": ["spindle_torque"]}},
}


def answers_of(r) -> list[dict]:
    """The answers of a batch, one line of JSON each ({index, status, body}), in the order asked."""
    assert r.headers["content-type"].startswith("application/x-ndjson")
    lines = [json.loads(line) for line in r.text.splitlines()]
    assert sorted(a["index"] for a in lines) == list(range(len(lines)))  # each item answered once
    return [{"status": a["status"], "body": a["body"]} for a in sorted(lines, key=lambda a: a["index"])]


def batch(client, items, status=200):
    r = client.post("/api/batch", json={"requests": [{"path": p, "body": b} for p, b in items]})
    assert r.status_code == status, r.text[:500]
    return {"answers": answers_of(r)}


def test_every_batchable_route_is_covered():
    assert set(BODIES) == set(BATCHABLE)


def test_each_item_is_answered_as_its_own_route_answers_it_in_the_order_asked(client):
    items = list(BODIES.items())
    for chunk in (items[:MAX_ITEMS], items[::-1][:3]):
        answers = batch(client, chunk)["answers"]
        assert len(answers) == len(chunk)
        for (path, body), answer in zip(chunk, answers):
            own = client.post(path, json=body)
            assert own.status_code == 200, own.text[:300]
            assert answer == {"status": 200, "body": own.json()}, path


def test_a_bad_item_gets_the_routes_own_error_and_the_others_their_answers(client):
    bad = {"process": {"pad_speed": 99.0}}
    items = [("/api/torques", {}), ("/api/simulate", bad), ("/api/kinematics", bad)]
    answers = batch(client, items)["answers"]
    assert answers[0]["status"] == 200 and answers[0]["body"] == client.post("/api/torques", json={}).json()
    for path, answer in zip(("/api/simulate", "/api/kinematics"), answers[1:]):
        own = client.post(path, json=bad)
        assert own.status_code == 422 and answer == {"status": 422, "body": own.json()}
        item = answer["body"]["detail"][0]
        assert item["field"] == "process.pad_speed" and item["value"] == 99.0 and "20" in item["allowed"]
    # a body that is not the route's schema (a string where a group belongs)
    answers = batch(client, [("/api/torques", {"process": "fast"})])["answers"]
    assert answers[0]["status"] == 422 and answers[0]["body"]["detail"][0]["field"].startswith("process")


def test_the_running_apps_limits_apply_to_each_item():
    with api_client(max_simulation_steps=1000) as c:
        body = {"simulation": {"duration": 60.0, "dt": 0.01}}  # 6000 steps
        own = c.post("/api/simulate", json=body)
        assert own.status_code == 422
        answers = batch(c, [("/api/simulate", body), ("/api/torques", {})])["answers"]
        assert answers[0] == {"status": 422, "body": own.json()}
        assert answers[1]["status"] == 200


def test_only_model_routes_and_at_most_eight_items(client):
    r = client.post("/api/batch", json={"requests": [{"path": "/api/studies", "body": {}}]})
    assert r.status_code == 422
    item = r.json()["detail"][0]
    assert item["field"] == "requests[0].path" and "/api/torques" in item["allowed"]
    for n in (0, MAX_ITEMS + 1):
        r = client.post("/api/batch", json={"requests": [{"path": "/api/torques", "body": {}}] * n})
        assert r.status_code == 422 and r.json()["detail"][0]["field"] == "requests"
        assert "8" in r.json()["detail"][0]["allowed"]
    r = client.post("/api/batch", json={"requests": [{"path": "/api/torques", "body": [1, 2]}]})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "requests[0].body"
    broken = client.post("/api/batch", content=b"{", headers={"Content-Type": "application/json"})
    assert broken.status_code == 422


def test_the_body_size_limit_covers_the_whole_batch():
    with api_client(max_body_bytes=4000) as c:
        padding = {"process": {"pad_speed": 1.0}, "note": "x" * 1500}
        r = c.post("/api/batch", json={"requests": [{"path": "/api/torques", "body": padding}] * 3})
        assert r.status_code == 413
        assert r.json()["detail"][0]["allowed"]
        assert batch(c, [("/api/torques", {})])["answers"][0]["status"] == 200


@pytest.mark.parametrize("n", [2, 5])
def test_a_batch_of_the_same_request_gives_the_same_answer_each_time(client, n):
    answers = batch(client, [("/api/torques", {"process": {"pressure": 20000.0}})] * n)["answers"]
    assert all(a == answers[0] for a in answers) and answers[0]["status"] == 200


def test_a_long_batch_blocks_no_other_request(client):
    # the batch is a coroutine: its items compute in the threadpool, and the server answers others meanwhile
    long = {"simulation": {"duration": 2000.0, "dt": 0.01}}  # 200,000 steps
    done = threading.Event()

    def run():
        batch(client, [("/api/simulate", long), ("/api/simulate", long)])
        done.set()

    worker = threading.Thread(target=run)
    worker.start()
    answered_during = 0
    while not done.is_set():
        assert client.get("/api/health").status_code == 200
        answered_during += not done.is_set()
    worker.join()
    assert answered_during >= 3


def test_a_quick_item_is_sent_before_a_slow_one(client):
    long = {"simulation": {"duration": 2000.0, "dt": 0.01}}
    r = client.post("/api/batch", json={"requests": [{"path": "/api/simulate", "body": long},
                                                     {"path": "/api/torques", "body": {}}]})
    assert [json.loads(line)["index"] for line in r.text.splitlines()] == [1, 0]


def test_a_fault_in_one_item_is_its_500_and_the_others_are_answered(monkeypatch):
    from cmp_explorer.api.routes import torques

    def broken(params):
        raise RuntimeError("a fault in the route")

    monkeypatch.setattr(torques, "compute", broken)
    with api_client() as c:
        fresh = {"process": {"pad_speed": 1.2345}}  # (not an answer held from an earlier test)
        answers = batch(c, [("/api/torques", fresh), ("/api/kinematics", {"field": {"grid": 11}})])["answers"]
        assert answers[0]["status"] == 500 and "fault" in answers[0]["body"]["detail"][0]["msg"]
        assert answers[1]["status"] == 200
        assert c.get("/api/health").status_code == 200  # and the server serves on
