<?xml version="1.0" encoding="UTF-8"?>
<!-- DDS permissions of the roll_predictor node (enclave /roll_predictor), default names and
     namespace. Exactly the node's graph: what it publishes, subscribes and serves (its
     parameter services: requests rq/.../*Request are read, replies rr/.../*Reply written),
     nothing else. A namespace or a remapping changes the names: edit them here and in
     policy.xml alike. Sign with the permissions CA (ros2 security create_permission does it
     from policy.xml) to get permissions.p7s. test/test_sros2.py checks every name against
     the names a running node registers. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="/roll_predictor">
      <subject_name>CN=/roll_predictor</subject_name>
      <validity>
        <not_before>2026-01-01T00:00:00</not_before>
        <not_after>2036-01-01T00:00:00</not_after>
      </validity>
      <allow_rule>
        <domains>
          <id_range>
            <min>0</min>
            <max>232</max>
          </id_range>
        </domains>
        <publish>
          <topics>
            <topic>rt/diagnostics</topic>
            <topic>rt/parameter_events</topic>
            <topic>rt/rosout</topic>
            <topic>rt/roll_predictor/state</topic>
            <topic>rt/roll_predictor/roll</topic>
            <topic>rt/roll_predictor/lateral_acceleration</topic>
            <topic>rt/roll_predictor/prediction</topic>
            <topic>rt/roll_predictor/warning_level</topic>
            <topic>rt/roll_predictor/roll_moment_arm</topic>
            <topic>rr/roll_predictor/describe_parametersReply</topic>
            <topic>rr/roll_predictor/get_parameter_typesReply</topic>
            <topic>rr/roll_predictor/get_parametersReply</topic>
            <topic>rr/roll_predictor/get_type_descriptionReply</topic>
            <topic>rr/roll_predictor/list_parametersReply</topic>
            <topic>rr/roll_predictor/set_parametersReply</topic>
            <topic>rr/roll_predictor/set_parameters_atomicallyReply</topic>
          </topics>
        </publish>
        <subscribe>
          <topics>
            <topic>rt/imu/data</topic>
            <topic>rt/vehicle/steering_angle</topic>
            <topic>rt/vehicle/speed</topic>
            <topic>rt/clock</topic>
            <topic>rq/roll_predictor/describe_parametersRequest</topic>
            <topic>rq/roll_predictor/get_parameter_typesRequest</topic>
            <topic>rq/roll_predictor/get_parametersRequest</topic>
            <topic>rq/roll_predictor/get_type_descriptionRequest</topic>
            <topic>rq/roll_predictor/list_parametersRequest</topic>
            <topic>rq/roll_predictor/set_parametersRequest</topic>
            <topic>rq/roll_predictor/set_parameters_atomicallyRequest</topic>
          </topics>
        </subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
