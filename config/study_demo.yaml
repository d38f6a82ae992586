# The shipped demo scenario as an `oeg study` file (docs/study.md): its surprises come at different
# steps, so OEG says them one at a time where MCE says them all before the start.
name: demo-rover
title: How does a rover explain its plan?
robot_domain: demo_robot_domain.pddl
robot_problem: demo_problem.pddl
human_domain: demo_human_domain.pddl
phrases: demo_phrases.yaml
explicability: tie-robust
conditions: [oeg, mce]
participants_per_condition: 20
seed: 1
min_steps: 4
intro: |
  A rover must send two images and two soil analyses to a lander that it can only reach by radio from
  the far end of a track. At each step, pick the action you expect it to do next; then you see what it
  did. The rover may tell you something about itself on the way.
picture:
  places: waypoint
  links: [can_traverse]
