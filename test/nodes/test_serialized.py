"""Messages serialized once (railvib_ros.nodes.serialized): the bytes rclpy would publish."""
from __future__ import annotations

import array
import operator

import numpy as np
import pytest
from geometry_msgs.msg import AccelStamped, WrenchStamped
from rclpy.serialization import serialize_message
from rosbags.typesys import get_typestore, Stores
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from railvib_ros.nodes.serialized import SerializedMessage, STAMP_FIELDS
from railvib_ros.protocol.step_record import FIELD_COUNT, LAYOUT_LABEL


@pytest.mark.parametrize(('message_type', 'value_path'), [
    (AccelStamped, 'accel.linear.z'), (WrenchStamped, 'wrench.force.z')])
def test_a_stamped_value_is_the_typed_message_byte_for_byte(message_type, value_path):
    message = message_type()
    message.header.frame_id = 'axle3_right'
    template = SerializedMessage(message, [*STAMP_FIELDS, value_path])
    for sec, nanosec, value in [(0, 0, 0.0), (1_797_492_702, 999_999_999, -123.456e3),
                                (7, 1_000_000, 9.81)]:
        template.set(sec, nanosec, value)
        message.header.stamp.sec, message.header.stamp.nanosec = sec, nanosec
        parent, name = value_path.rsplit('.', 1)
        setattr(operator.attrgetter(parent)(message), name, value)
        assert template.serialized() == serialize_message(message)
        # and a CDR reader that is not rclpy reads the same message
        typestore = get_typestore(Stores.ROS2_KILTED)
        decoded = typestore.deserialize_cdr(template.serialized(),
                                            f'geometry_msgs/msg/{message_type.__name__}')
        assert (decoded.header.stamp.sec, decoded.header.stamp.nanosec) == (sec, nanosec)
        assert decoded.header.frame_id == 'axle3_right'


def test_the_step_record_is_written_into_its_message_bytes():
    message = Float64MultiArray()
    message.layout.dim = [MultiArrayDimension(label=LAYOUT_LABEL, size=FIELD_COUNT,
                                              stride=FIELD_COUNT)]
    message.data = array.array('d', bytes(8 * FIELD_COUNT))
    template = SerializedMessage(message, [])
    record = template.trailing_float64('data')
    record[:] = np.linspace(-1.0, 1.0, FIELD_COUNT) * 1e5
    message.data = array.array('d', record.tobytes())
    assert template.serialized() == serialize_message(message)


def test_a_field_that_is_not_a_number_is_refused():
    with pytest.raises(TypeError, match='header.frame_id: not a number field'):
        SerializedMessage(AccelStamped(), ['header.frame_id'])
