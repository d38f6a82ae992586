# The seed paper's human study as an `oeg study` file (docs/study.md): the authors' rover pair,
# problem p01, OEG against MCE between subjects. Paths are relative to this file.
name: rovers-p01
title: How does a Mars rover explain its plan?
robot_domain: ../data/rovers/oeg-robot-domain.pddl
robot_problem: ../data/rovers/oeg-p01.pddl
human_domain: ../data/rovers/human-domain-H.pddl
explicability: tie-robust
conditions: [oeg, mce]
participants_per_condition: 20
seed: 1
min_steps: 4
intro: |
  A rover on Mars has to take pictures of two objectives, analyse a rock and a soil sample and send
  everything to the lander. The picture shows the waypoints it can drive between, where it starts, the
  lander and the goals. At each step, pick the action you expect the rover to do next; then you see what
  it did. The rover may tell you something about itself on the way.
picture:
  places: waypoint
  links: [can_traverse]
