# yaml-language-server: $schema=../../schemas/mission.schema.json
#
# The reference field test, on a generated mine of about 200 m of drifts: 3 agents and 7
# inspection points; the operator adds T7 at 116 s.
kind: Mission
name: field_demo
description: Three quadrotors inspect seven points in a mine; T7 is added during the mission.
map:
  generator: {type: tunnels, seed: 7, size_m: [120, 60, 8], resolution_m: 0.5}
  risk: {radius_m: 2.0, unknown_cost: 10.0, distance_cost: 1.0}
agents:
  - name: uav1
    library: ../../capability_libraries/px4_quadrotor.yaml
    start_m: [4.0, 30.0, 1.0]
    speed_mps: 1.0
    link: udpin:127.0.0.1:14540
  - name: uav2
    library: ../../capability_libraries/px4_quadrotor.yaml
    start_m: [4.0, 32.0, 1.0]
    speed_mps: 1.0
    capabilities: [gas_sensor]
    link: udpin:127.0.0.1:14541
  - name: uav3
    library: ../../capability_libraries/px4_quadrotor.yaml
    start_m: [4.0, 28.0, 1.0]
    speed_mps: 1.0
    link: udpin:127.0.0.1:14542
tasks:
  - {id: T1, location_m: [30.0, 30.0, 2.0], dwell_s: 10}
  - {id: T2, location_m: [55.0, 30.0, 2.0], dwell_s: 10}
  - {id: T3, location_m: [30.0, 50.0, 2.0], dwell_s: 10}
  - {id: T4, location_m: [30.0, 10.0, 2.0], dwell_s: 10, requires: gas_sensor}
  - {id: T5, location_m: [80.0, 30.0, 2.0], dwell_s: 10}
  - {id: T6, location_m: [55.0, 50.0, 2.0], dwell_s: 10}
  - {id: T7, location_m: [55.0, 10.0, 2.0], dwell_s: 10, added_at_s: 116}
auction:
  rate_hz: 0.2
  policy: reactive
  reallocation: {policy: assume_done, timeout_s: 30}
  heartbeat_timeout_s: 5
default_behaviour:
  idle_timeout_s: 20
