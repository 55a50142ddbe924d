"""Smoke test: rclpy and the DDS middleware work in this environment (publish -> receive)."""

import time

TIMEOUT_S = 5.0


def test_publish_subscribe_float64(ros_context, executor):
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from std_msgs.msg import Float64

    node = Node('roll_predictor_smoke', context=ros_context)
    try:
        received = []
        pub = node.create_publisher(Float64, 'smoke/value', qos_profile_sensor_data)
        node.create_subscription(
            Float64, 'smoke/value', lambda msg: received.append(msg.data),
            qos_profile_sensor_data)
        executor.add_node(node)

        deadline = time.monotonic() + TIMEOUT_S
        while not received and time.monotonic() < deadline:
            pub.publish(Float64(data=1.25))
            executor.spin_once(timeout_sec=0.05)

        assert received, f'no message received within {TIMEOUT_S} s'
        assert received[0] == 1.25
    finally:
        executor.remove_node(node)
        node.destroy_node()
