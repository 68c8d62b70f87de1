"""Fixtures of the interop tests: Python stubs generated from proto/, and a real mocapd.

The daemon binary is taken from $MOCAPD (default: target/debug/mocapd); grpcurl from $GRPCURL
(default: grpcurl on PATH, then ~/go/bin/grpcurl).
"""

import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import grpc
import pytest
from grpc_tools import protoc

ROOT = Path(__file__).resolve().parents[2]
PROTO = ROOT / "proto"


def _generate_stubs() -> Path:
    out = Path(tempfile.mkdtemp(prefix="mocap-stubs-"))
    include = Path(protoc.__file__).parent / "_proto"
    code = protoc.main(
        [
            "protoc",
            f"-I{PROTO}",
            f"-I{include}",
            f"--python_out={out}",
            f"--grpc_python_out={out}",
            str(PROTO / "mocap" / "v1" / "mocap.proto"),
        ]
    )
    assert code == 0, "protoc failed on proto/mocap/v1/mocap.proto"
    for d in [out / "mocap", out / "mocap" / "v1"]:
        (d / "__init__.py").touch()
    return out


sys.path.insert(0, str(_generate_stubs()))

from mocap.v1 import mocap_pb2, mocap_pb2_grpc  # noqa: E402


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Daemon:
    """A mocapd process on a loopback port."""

    def __init__(self, args, tmp: Path):
        self.port = free_port()
        self.address = f"127.0.0.1:{self.port}"
        binary = os.environ.get("MOCAPD", str(ROOT / "target" / "debug" / "mocapd"))
        self.log = open(tmp / "mocapd.log", "w+")
        self.proc = subprocess.Popen(
            [binary, *args, "--listen", self.address], stdout=self.log, stderr=subprocess.STDOUT
        )
        self.channel = grpc.insecure_channel(self.address)
        self.stub = mocap_pb2_grpc.InertialMocapStub(self.channel)
        deadline = time.monotonic() + 20
        while True:
            try:
                if self.stub.ListAvatars(mocap_pb2.ListAvatarsRequest(), timeout=1).avatars[0].has_frames:
                    break
            except grpc.RpcError:
                pass
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.log.seek(0)
                raise RuntimeError("mocapd did not come up:\n" + self.log.read())
            time.sleep(0.1)

    def stop(self) -> int:
        self.channel.close()
        self.proc.terminate()
        try:
            return self.proc.wait(timeout=10)
        finally:
            self.log.close()


@pytest.fixture(scope="session")
def pb():
    return mocap_pb2


@pytest.fixture(scope="session")
def daemon(tmp_path_factory):
    """mocapd on its simulated suit, holding 2 s of frames so eviction is observable."""
    tmp = tmp_path_factory.mktemp("mocapd")
    config = tmp / "mocapd.toml"
    metrics_port = free_port()
    config.write_text(
        f"""
[store]
seconds = 2.0

[metrics]
listen = "127.0.0.1:{metrics_port}"

[[avatar]]
id = 0
name = "interop"
rate_hz = 120

[[source]]
kind = "simulated"
avatar = 0
"""
    )
    d = Daemon(["--config", str(config)], tmp)
    d.metrics_url = f"http://127.0.0.1:{metrics_port}/metrics"
    yield d
    assert d.stop() == 0, "mocapd did not exit cleanly on SIGTERM"


@pytest.fixture(scope="session")
def grpcurl():
    found = os.environ.get("GRPCURL") or shutil.which("grpcurl")
    if not found:
        candidate = Path.home() / "go" / "bin" / "grpcurl"
        found = str(candidate) if candidate.exists() else None
    if not found:
        pytest.fail("grpcurl is not installed (.ci/run installs it with go install)")
    return found
