<?xml version="1.0" encoding="UTF-8"?>
<!--
  SROS2 access-control policy for the oeg_ros nodes (docs/security.md: "ROS 2 security (SROS2)").
  Each node runs in its own enclave and may publish and subscribe only what its role needs.
  /human_model/update is published by an operator enclave only. Generate keys and signed
  permissions with:  ros2 security generate_artifacts -k <keystore> -p config/sros2_policy.xml
  Lifecycle and parameter services are allowed for each node (a lifecycle manager, ros2 param).
-->
<policy version="0.2.0">
  <enclaves>
    <enclave path="/oeg_ros/rover_executor">
      <profiles>
        <profile ns="/" node="rover_executor">
          <topics publish="ALLOW">
            <topic>plan</topic>
            <topic>plan_step</topic>
            <topic>diagnostics</topic>
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>explainer/status</topic>
            <topic>explanation</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/change_state</service>
            <service>~/get_state</service>
            <service>~/get_available_states</service>
            <service>~/get_available_transitions</service>
            <service>~/get_transition_graph</service>
            <service>~/describe_parameters</service>
            <service>~/get_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/oeg_ros/explainer">
      <profiles>
        <profile ns="/" node="explainer">
          <topics publish="ALLOW">
            <topic>explanation</topic>
            <topic>explainer/status</topic>
            <topic>diagnostics</topic>
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>plan</topic>
            <topic>plan_step</topic>
            <topic>human_model/update</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/change_state</service>
            <service>~/get_state</service>
            <service>~/describe_parameters</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/oeg_ros/mock_human">
      <profiles>
        <profile ns="/" node="mock_human">
          <topics publish="ALLOW">
            <topic>human/feedback</topic>
            <topic>diagnostics</topic>
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>plan</topic>
            <topic>plan_step</topic>
            <topic>explanation</topic>
            <topic>human_model/update</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/change_state</service>
            <service>~/get_state</service>
            <service>~/describe_parameters</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/oeg_ros/operator">
      <profiles>
        <profile ns="/" node="operator">
          <topics publish="ALLOW">
            <topic>human_model/update</topic>
            <topic>rosout</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>plan</topic>
            <topic>plan_step</topic>
            <topic>explanation</topic>
            <topic>explainer/status</topic>
            <topic>human/feedback</topic>
            <topic>diagnostics</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
