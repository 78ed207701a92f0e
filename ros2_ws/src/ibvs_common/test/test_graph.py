import threading
import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from std_srvs.srv import Trigger

from ibvs_common.graph import call_service
from ibvs_testing import ros_probe_node

pytestmark = pytest.mark.ros


class SlowServer:
    """A ``Trigger`` server in its own context and thread whose first answer comes after ``first_delay`` s."""

    def __init__(self, first_delay: float) -> None:
        self.first_delay, self.requests = first_delay, 0
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._serve)

    def __enter__(self) -> "SlowServer":
        self._thread.start()
        self._ready.wait(10.0)
        return self

    def __exit__(self, *_) -> None:
        self._stop.set()
        self._thread.join(10.0)

    def _answer(self, _request, response):
        self.requests += 1
        if self.requests == 1:
            time.sleep(self.first_delay)
        response.success, response.message = True, f"answer {self.requests}"
        return response

    def _serve(self) -> None:
        with ros_probe_node("slow_server") as node:
            node.create_service(Trigger, "slow_start", self._answer)
            executor = SingleThreadedExecutor(context=node.context)
            executor.add_node(node)
            self._ready.set()
            while not self._stop.is_set():
                executor.spin_once(timeout_sec=0.05)
            executor.shutdown()


def test_a_request_unanswered_for_resend_after_is_sent_again_and_the_first_answer_is_taken(probe):
    with SlowServer(first_delay=1.5) as server:
        client = probe.create_client(Trigger, "slow_start")
        started = time.monotonic()
        response = call_service(probe, client, Trigger.Request(), 20.0, resend_after=0.3)
        assert response is not None and response.success
        assert response.message == "answer 1", "the first request's answer, the first to come"
        assert time.monotonic() - started >= 1.5
        deadline = time.monotonic() + 5.0
        while server.requests < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert server.requests >= 2, "the request was sent again while the first went unanswered"


def test_without_resend_a_request_is_sent_once_and_a_late_answer_past_the_timeout_is_none(probe):
    with SlowServer(first_delay=2.0) as server:
        client = probe.create_client(Trigger, "slow_start")
        assert call_service(probe, client, Trigger.Request(), 1.0) is None
        assert server.requests == 1
        response = call_service(probe, client, Trigger.Request(), 10.0)
        assert response is not None and response.message == "answer 2"


def test_a_service_that_never_appears_gives_none_within_the_timeout(probe):
    client = probe.create_client(Trigger, "nobody_serves_this")
    started = time.monotonic()
    assert call_service(probe, client, Trigger.Request(), 0.5, resend_after=0.1) is None
    assert time.monotonic() - started < 5.0
