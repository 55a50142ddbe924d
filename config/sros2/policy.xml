<?xml version="1.0" encoding="UTF-8"?>
<!-- SROS2 policy of the roll_predictor node: the source of permissions.xml for
       ros2 security create_permission KEYSTORE /roll_predictor config/sros2/policy.xml
     (ROS names; sros2 maps topics to rt/..., service requests to rq/...Request, replies to
     rr/...Reply). Default node name and namespace. -->
<policy version="0.2.0">
  <enclaves>
    <enclave path="/roll_predictor">
      <profiles>
        <profile ns="/" node="roll_predictor">
          <topics publish="ALLOW">
            <topic>/diagnostics</topic>
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
            <topic>/roll_predictor/state</topic>
            <topic>/roll_predictor/roll</topic>
            <topic>/roll_predictor/lateral_acceleration</topic>
            <topic>/roll_predictor/prediction</topic>
            <topic>/roll_predictor/warning_level</topic>
            <topic>/roll_predictor/roll_moment_arm</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/imu/data</topic>
            <topic>/vehicle/steering_angle</topic>
            <topic>/vehicle/speed</topic>
            <topic>/clock</topic>
          </topics>
          <services reply="ALLOW">
              <service>~/describe_parameters</service>
              <service>~/get_parameter_types</service>
              <service>~/get_parameters</service>
              <service>~/get_type_description</service>
              <service>~/list_parameters</service>
              <service>~/set_parameters</service>
              <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
