"""Flow-control reports (railvib_ros.protocol.flow): who holds the graph back, and for how long."""
from __future__ import annotations

import numpy as np

from railvib_ros.protocol.flow import FRESH_S, ProgressBook, recorder_report, simulator_report
from railvib_ros.protocol.step_record import encode_record, FIELD_COUNT, run_and_step_of


def test_the_slowest_fresh_simulator_on_the_stream_paces_the_generator():
    book = ProgressBook()
    assert book.consumed('a', 0.0) is None
    assert book.add(simulator_report('/car1/vehicle_simulator', 'a', 900), 0.0)
    assert book.add(simulator_report('/car2/vehicle_simulator', 'a', 400), 0.0)
    assert book.add(simulator_report('/car3/vehicle_simulator', 'b', 10), 0.0)
    assert book.consumed('a', 1.0) == 400  # the slower of the two on stream a
    assert book.add(simulator_report('/car2/vehicle_simulator', 'a', 950), 1.0)
    assert book.consumed('a', 1.0) == 900
    # a consumer that stopped reporting (killed) stops holding the stream back
    assert book.consumed('a', 1.0 + FRESH_S + 0.1) is None


def test_recorders_count_only_for_the_run_they_received():
    book = ProgressBook()
    topic = '/railvib/vehicle/step'
    assert book.add(recorder_report('/bag_recorder', {topic: (7, 120)}), 0.0)
    assert book.add(recorder_report('/other', {'/x/railvib/vehicle/step': (7, 5)}), 0.0)
    assert book.received(topic, 7, 0.5) == 120
    assert book.received(topic, 8, 0.5) is None  # an earlier run's records: not ours
    assert book.received(topic, 7, FRESH_S + 0.1) is None


def test_the_slowest_recorder_of_a_per_wheel_topic_by_the_stamps_of_this_run():
    book = ProgressBook()
    topic = '/railvib/vehicle/contact_force/axle1_left'
    assert book.add(recorder_report('/bag_recorder', {}, {topic: 5_000_000}), 0.0)
    assert book.add(recorder_report('/other', {}, {topic: 3_000_000}), 0.0)
    assert book.add(recorder_report('/old', {}, {topic: 900_000}), 0.0)
    # the run's first stamp was 1 ms: /old's last message is another run's, it does not count
    assert book.stamp(topic, 1_000_000, 0.5) == 3_000_000
    assert book.stamp('/railvib/vehicle/contact_force/axle2_left', 1_000_000, 0.5) is None
    assert book.stamp(topic, 1_000_000, FRESH_S + 0.1) is None
    # a recorder of 0.2, which reports no stamps, holds no per-wheel topic back
    assert book.add('{"node": "/r", "steps": {"/railvib/vehicle/step": [1, 5]}}', 0.0)
    assert book.stamp(topic, 1_000_000, 0.5) == 3_000_000


def test_malformed_reports_are_refused():
    book = ProgressBook()
    for text in ('', 'null', '[1]', '{"node": "/n"}', '{"node": "/n", "steps": {"t": [1]}}',
                 '{"node": "/n", "stream": "a", "consumed": "x"}',
                 '{"node": "/n", "steps": {}, "stamps": {"t": "x"}}'):
        assert not book.add(text, 0.0), text
    assert book.consumed('a', 0.0) is None


def test_run_and_step_are_read_from_the_serialised_record():
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    from railvib_ros.model.outputs import StepResult
    from railvib_ros.protocol.step_record import LAYOUT_LABEL

    record = np.zeros(FIELD_COUNT)
    result = StepResult(time_s=0.5, step_index=500, hub_acceleration_m_per_s2=np.ones(8),
                        contact_force_n=np.ones(8), contact_lost=np.zeros(8, bool),
                        floor_acceleration_m_per_s2=np.zeros(3))
    encode_record(result, step_index=500, stiffness_n_per_m=1e8, damping_n_s_per_m=1e3,
                  starved=False, out=record, run_id=2 ** 52 - 3)
    message = Float64MultiArray(data=record.tolist())
    message.layout.dim = [MultiArrayDimension(label=LAYOUT_LABEL, size=FIELD_COUNT,
                                              stride=FIELD_COUNT)]
    assert run_and_step_of(serialize_message(message)) == (2 ** 52 - 3, 500)


def test_the_book_takes_reports_while_another_thread_asks():
    # the executor thread adds reports (new consumers too) while a worker thread asks
    import sys
    import threading

    from railvib_ros.protocol.flow import ProgressBook, recorder_report, simulator_report

    book = ProgressBook()
    errors: list[BaseException] = []
    stop = threading.Event()

    def ask() -> None:
        try:
            while not stop.is_set():
                book.consumed('s', 0.0)
                book.received('/step', 1, 0.0)
        except BaseException as exc:  # noqa: BLE001 - the failure under test
            errors.append(exc)

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)   # switch threads as often as possible
    try:
        worker = threading.Thread(target=ask)
        worker.start()
        for index in range(20000):
            book.add(simulator_report(f'sim{index}', 's', index), 0.0)
            book.add(recorder_report(f'rec{index}', {'/step': (1, index)}), 0.0)
        stop.set()
        worker.join()
    finally:
        sys.setswitchinterval(interval)
    assert errors == []
    assert book.consumed('s', 0.0) == 0 and book.received('/step', 1, 0.0) == 0
