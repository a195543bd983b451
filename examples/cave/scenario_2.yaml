# yaml-language-server: $schema=../../schemas/mission.schema.json
#
# Reference cave scenario (ii): the same 25 points, the 5 agents start at the far end of the cave.
# Points were placed by missionctl.maps.placement (pick_task_points seed 1, clearance
# 1.5 m; pick_starts on the floor) on the generated cave below.
kind: Mission
name: cave_scenario_2
description: "Reference cave scenario (ii): the same 25 points, the 5 agents start at the far end of the cave."
map:
  generator: {type: cave, seed: 5, size_m: [80, 80, 20], resolution_m: 0.5}
  risk: {radius_m: 2.0, unknown_cost: 10.0, distance_cost: 1.0}
agents:
  - name: uav1
    library: ../../capability_libraries/px4_quadrotor.yaml
    start_m: [5, 70.5, 3.5]
    speed_mps: 1.0
  - name: uav2
    library: ../../capability_libraries/px4_quadrotor.yaml
    start_m: [7.5, 71.5, 3.5]
    speed_mps: 1.0
  - name: uav3
    library: ../../capability_libraries/px4_quadrotor.yaml
    start_m: [5, 68.5, 3.5]
    speed_mps: 1.0
  - name: uav4
    library: ../../capability_libraries/px4_quadrotor.yaml
    start_m: [7, 69.5, 3]
    speed_mps: 1.0
  - name: uav5
    library: ../../capability_libraries/px4_quadrotor.yaml
    start_m: [9, 68.5, 3.5]
    speed_mps: 1.0
tasks:
  - {id: T1, location_m: [51.5, 6, 10], dwell_s: 5}
  - {id: T2, location_m: [5, 71.5, 7], dwell_s: 5}
  - {id: T3, location_m: [68.5, 67.5, 6.5], dwell_s: 5}
  - {id: T4, location_m: [19.5, 32.5, 13.5], dwell_s: 5}
  - {id: T5, location_m: [53, 39, 15.5], dwell_s: 5}
  - {id: T6, location_m: [33.5, 17.5, 7], dwell_s: 5}
  - {id: T7, location_m: [13, 52, 9], dwell_s: 5}
  - {id: T8, location_m: [62.5, 24.5, 6], dwell_s: 5}
  - {id: T9, location_m: [36, 42, 7], dwell_s: 5}
  - {id: T10, location_m: [60, 52.5, 8], dwell_s: 5}
  - {id: T11, location_m: [65.5, 34, 15.5], dwell_s: 5}
  - {id: T12, location_m: [38.5, 29.5, 8], dwell_s: 5}
  - {id: T13, location_m: [44.5, 15.5, 10], dwell_s: 5}
  - {id: T14, location_m: [58, 63.5, 5.5], dwell_s: 5}
  - {id: T15, location_m: [28.5, 26, 12.5], dwell_s: 5}
  - {id: T16, location_m: [17.5, 42.5, 10.5], dwell_s: 5}
  - {id: T17, location_m: [9.5, 62, 8.5], dwell_s: 5}
  - {id: T18, location_m: [56.5, 32.5, 8.5], dwell_s: 5}
  - {id: T19, location_m: [68.5, 57.5, 5.5], dwell_s: 5}
  - {id: T20, location_m: [45, 38.5, 9.5], dwell_s: 5}
  - {id: T21, location_m: [30.5, 35.5, 11.5], dwell_s: 5}
  - {id: T22, location_m: [56.5, 13.5, 10.5], dwell_s: 5}
  - {id: T23, location_m: [56.5, 45, 10.5], dwell_s: 5}
  - {id: T24, location_m: [20, 24, 13.5], dwell_s: 5}
  - {id: T25, location_m: [41.5, 48, 8], dwell_s: 5}
auction:
  rate_hz: 0.2
  policy: reactive
  reallocation: {policy: assume_done, timeout_s: 30}
  heartbeat_timeout_s: 5
default_behaviour:
  idle_timeout_s: 20
