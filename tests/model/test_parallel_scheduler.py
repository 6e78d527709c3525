"""Dask scheduler addresses and lost clusters: one line, within a stated time, never a hang."""
import socket
import socketserver
import subprocess
import sys
import threading

import pytest

from evtms.core.parameters import ParameterError
from evtms.model import parallel
from evtms.model.parallel import Executor, check_scheduler_address


@pytest.mark.parametrize("address", ["not a url", "foo://x:1", "tcp://host", "tcp://host:0", "tcp://host:70000", ""])
def test_bad_addresses_are_one_line(address):
    with pytest.raises(ParameterError, match="expected the address of a Dask scheduler"):
        check_scheduler_address(address)


@pytest.mark.parametrize("address", ["tcp://10.0.0.5:8786", "127.0.0.1:8786", "tls://sched.example.org:8786",
                                     "tcp://[::1]:8786"])
def test_good_addresses(address):
    assert check_scheduler_address(f" {address} ") == address


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Http(socketserver.BaseRequestHandler):
    def handle(self):
        self.request.sendall(b"HTTP/1.1 200 OK\r\nContent-Length: 5\r\n\r\nhello" * 4)


@pytest.fixture
def quick_timeouts(monkeypatch):
    monkeypatch.setattr(parallel, "SCHEDULER_CONNECT_TIMEOUT_SECONDS", 3.0)
    monkeypatch.setattr(parallel, "WORKERS_LOST_TIMEOUT_SECONDS", 2.0)
    monkeypatch.setattr(parallel, "_WATCH_SECONDS", 0.5)


def test_nothing_listening_is_one_line(quick_timeouts):
    with Executor("dask", 1, f"tcp://127.0.0.1:{_free_port()}") as ex:
        with pytest.raises(ParameterError, match="no Dask scheduler answered"):
            ex.map(str, [1, 2])


def test_a_web_server_is_not_a_scheduler(quick_timeouts):
    server = socketserver.TCPServer(("127.0.0.1", 0), _Http)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        with Executor("dask", 1, f"tcp://127.0.0.1:{server.server_address[1]}") as ex:
            with pytest.raises(ParameterError, match="no Dask scheduler answered"):
                ex.map(str, [1, 2])
    finally:
        server.shutdown()
        server.server_close()


def test_a_cluster_without_workers_stops_with_one_line(quick_timeouts):
    from distributed import LocalCluster

    with LocalCluster(n_workers=0, processes=False, dashboard_address=":0") as cluster:
        with Executor("dask", 1, cluster.scheduler_address) as ex:
            with pytest.raises(ParameterError, match="no worker for 2 s; 0 of 2 tasks finished"):
                ex.map(str, [1, 2])


def test_cli_rejects_a_bad_scheduler_before_work():
    r = subprocess.run([sys.executable, "-m", "evtms", "map", "--part", "campaign", "--scheduler", "foo://x:1"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "--scheduler" in r.stderr, r.stderr
