"""Make the committed MCAP test files in this folder (run: python tests/data/mcap/make_files.py).

Every file is written by the real writers (mcap_ros2.writer, dropkit.io.mcap_export, which uses
mcap.writer) from samples that :func:`imu_z` / :func:`batched` regenerate deterministically, so
the tests compare the reader against these functions, not against stored reader output.

* ``imu_ros2.mcap``     200 ROS 2 sensor_msgs/msg/Imu messages at 1 kHz on ``/imu/rail``
* ``batched_cut.mcap``  a 2-channel protobuf-batched log cut at 60 % of its length (power loss)
* ``empty.mcap``        0 bytes
* ``csv_renamed.mcap``  a DEWESoft-like CSV with the wrong extension
* ``random.mcap``       1 KiB of random bytes
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
T0_NS = 1_772_323_200_000_000_000  # 2026-03-01T00:00:00Z
IMU_N, IMU_FS = 200, 1000.0
BATCH_FS, BATCH_N, BATCH_BLOCK = 10_000.0, 4000, 200

IMU_MSGDEF = """std_msgs/Header header
geometry_msgs/Quaternion orientation
float64[9] orientation_covariance
geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance
geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: geometry_msgs/Quaternion
float64 x
float64 y
float64 z
float64 w
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
"""


def imu_z() -> np.ndarray:
    """linear_acceleration.z of the IMU file, m/s²: gravity reaction + a 50 Hz tone + noise."""
    t = np.arange(IMU_N) / IMU_FS
    rng = np.random.default_rng(2026)
    return 9.80665 + 0.5 * np.sin(2 * np.pi * 50.0 * t) + 0.01 * rng.standard_normal(IMU_N)


def batched() -> np.ndarray:
    """(2, BATCH_N) samples of the batched file, m/s²."""
    return np.random.default_rng(7).standard_normal((2, BATCH_N))


def write_imu(path: Path) -> None:
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer

    z = imu_z()
    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=4096, compression=CompressionType.ZSTD)
        schema = w.register_msgdef("sensor_msgs/msg/Imu", IMU_MSGDEF)
        for i in range(IMU_N):
            t = T0_NS + i * 1_000_000
            msg = {
                "header": {"stamp": {"sec": t // 10**9, "nanosec": t % 10**9},
                           "frame_id": "imu_rail"},
                "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
                "orientation_covariance": [0.0] * 9,
                "angular_velocity": {"x": 0.0, "y": 0.0, "z": 0.0},
                "angular_velocity_covariance": [0.0] * 9,
                "linear_acceleration": {"x": 0.0, "y": 0.0, "z": float(z[i])},
                "linear_acceleration_covariance": [0.0] * 9,
            }
            # log_time: receive time, 0–3 ms late, deliberately not monotone with the stamps
            late = (i * 7919) % 3_000_000
            w.write_message("/imu/rail", schema, msg, log_time=t + late, publish_time=t + late)
        w.finish()


def write_batched_cut(path: Path) -> None:
    from dropkit.io.mcap_export import write_batched_mcap
    from dropkit.recording import Channel, Recording

    rec = Recording(batched(), BATCH_FS, (Channel("a", "rail"), Channel("b", "ballast")))
    full = path.with_suffix(".full")
    write_batched_mcap(rec, full, block_size=BATCH_BLOCK, chunk_size=4096)
    data = full.read_bytes()
    full.unlink()
    path.write_bytes(data[: int(len(data) * 0.6)])


def main() -> None:
    write_imu(HERE / "imu_ros2.mcap")
    write_batched_cut(HERE / "batched_cut.mcap")
    (HERE / "empty.mcap").write_bytes(b"")
    (HERE / "csv_renamed.mcap").write_text(
        "Time;rail;sleeper\n[s];[g];[g]\n0.0000;0.01;0.02\n0.0001;0.03;0.01\n", encoding="utf-8"
    )
    (HERE / "random.mcap").write_bytes(np.random.default_rng(3).bytes(1024))


if __name__ == "__main__":
    main()
