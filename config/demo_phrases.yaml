# Narration phrases for the demo rover (demo_robot_domain.pddl).
# Format: see the top of oeg_ros/narration.py. Action phrases complete
# "Before I ...", with the action's own parameters as {?param} slots;
# predicate phrases are statements, with the atom's arguments as {0}, {1}, ...

actions:
  navigate: "drive from {?y} to {?z}"
  calibrate: "calibrate {?i} on {?t} at {?w}"
  take_image: "take the image of {?o} with {?i}"
  sample_soil: "take a soil sample at {?p}"
  drop: "drop the sample from {?s}"
  communicate_image_data: "send the image of {?o} to {?l}"
  communicate_soil_data: "send the soil analysis of {?p} to {?l}"

predicates:
  at: "{0} is at {1}"
  at_lander: "{0} is at {1}"
  can_traverse: "{0} can drive from {1} to {2}"
  visible: "{1} is in radio range of {0}"
  on_board: "{0} is mounted on {1}"
  calibration_target: "{1} is the calibration target of {0}"
  visible_from: "{0} can be seen from {1}"
  calibrated: "{0} is calibrated for {1}"
  memory_free: "the camera memory of {0} is free"
  have_image: "{0} holds an image of {1}"
  store_of: "{0} is the sample store of {1}"
  empty: "{0} is empty"
  full: "{0} is full"
  at_soil_sample: "there is soil to sample at {0}"
  have_soil_analysis: "{0} holds the soil analysis of {1}"
  communicated_image_data: "the image of {0} has been sent"
  communicated_soil_data: "the soil analysis of {0} has been sent"
