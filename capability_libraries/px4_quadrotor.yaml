# yaml-language-server: $schema=../schemas/capability_library.schema.json
#
# The reference action library for a PX4 quadrotor (DESIGN.md), plus what the default
# behaviour needs: return home and land. Synthesizing "At goal point" from it gives the
# reference task tree; synthesizing [At home, Is landed] gives the default tree.
kind: CapabilityLibrary
name: px4_quadrotor
description: PX4 quadrotor flown in OFFBOARD position control in a local ENU frame.
conditions:
  - name: Is flying
    description: Airborne; sensed from the vehicle's landed state.
actions:
  - name: Set home location
    post: [Has home location]
  - name: Arm
    post: [Is armed]
  - name: Set flight mode OFFBOARD
    post: [In OFFBOARD mode]
  - name: Takeoff
    pre: [Has home location, Is armed, In OFFBOARD mode]
    post: [Is flying]
  - name: Update path
    post: [Has path]
  - name: Follow path
    pre: [Is flying, Has path]
    post: [At goal point]
  - name: Return home
    pre: [Is flying, Has home location]
    post: [At home]
  - name: Land
    pre: [At home]
    post: [Is landed]
goals:
  tasks:
    inspect: At goal point
  default: [At home, Is landed]
