; The world patrolling_controller_node.cpp sets up (see SOURCE.md), all waypoints to patrol.
(define (problem patrol_1) (:domain patrol)
(:objects r2d2 - robot wp_control wp1 wp2 wp3 wp4 - waypoint)
(:init
  (robot_at r2d2 wp_control)
  (connected wp_control wp1) (connected wp1 wp_control)
  (connected wp_control wp2) (connected wp2 wp_control)
  (connected wp_control wp3) (connected wp3 wp_control)
  (connected wp_control wp4) (connected wp4 wp_control))
(:goal (and (patrolled wp1) (patrolled wp2) (patrolled wp3) (patrolled wp4))))
