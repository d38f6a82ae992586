; Demo scenario of oeg_ros, temporal variant: the robot's model M^R of the rover
; in demo_robot_domain.pddl written as PlanSys2 writes domains, with durative
; actions (durations are read and ignored by oeg_ros). Same problem file
; (demo_problem.pddl), same three things that are easy to get wrong; what a
; person believes is demo_temporal_human_domain.pddl.

(define (domain demo_rover)
  (:requirements :strips :typing :durative-actions)
  (:types rover waypoint store camera objective lander)

  (:predicates
    (at ?r - rover ?w - waypoint)
    (at_lander ?l - lander ?w - waypoint)
    (can_traverse ?r - rover ?x - waypoint ?y - waypoint)
    (visible ?x - waypoint ?y - waypoint)
    (on_board ?i - camera ?r - rover)
    (calibration_target ?i - camera ?t - objective)
    (visible_from ?o - objective ?w - waypoint)
    (calibrated ?i - camera ?r - rover)
    (memory_free ?r - rover)
    (have_image ?r - rover ?o - objective)
    (store_of ?s - store ?r - rover)
    (empty ?s - store)
    (full ?s - store)
    (at_soil_sample ?w - waypoint)
    (have_soil_analysis ?r - rover ?w - waypoint)
    (communicated_image_data ?o - objective)
    (communicated_soil_data ?w - waypoint))

  (:durative-action navigate
    :parameters (?r - rover ?y - waypoint ?z - waypoint)
    :duration (= ?duration 5)
    :condition (and (at start (at ?r ?y)) (at start (can_traverse ?r ?y ?z)))
    :effect (and (at start (not (at ?r ?y))) (at end (at ?r ?z))))

  (:durative-action calibrate
    :parameters (?r - rover ?i - camera ?t - objective ?w - waypoint)
    :duration (= ?duration 2)
    :condition (and (at start (on_board ?i ?r)) (at start (calibration_target ?i ?t))
                    (at start (visible_from ?t ?w)) (over all (at ?r ?w)))
    :effect (at end (calibrated ?i ?r)))

  (:durative-action take_image
    :parameters (?r - rover ?o - objective ?i - camera ?w - waypoint)
    :duration (= ?duration 2)
    :condition (and (at start (on_board ?i ?r)) (at start (calibrated ?i ?r)) (at start (memory_free ?r))
                    (over all (at ?r ?w)) (over all (visible_from ?o ?w)))
    :effect (and (at start (not (memory_free ?r))) (at end (have_image ?r ?o)) (at end (not (calibrated ?i ?r)))))

  (:durative-action sample_soil
    :parameters (?r - rover ?s - store ?p - waypoint)
    :duration (= ?duration 3)
    :condition (and (at start (at_soil_sample ?p)) (at start (store_of ?s ?r)) (at start (empty ?s))
                    (over all (at ?r ?p)))
    :effect (and (at start (not (empty ?s))) (at end (full ?s))
                 (at end (have_soil_analysis ?r ?p)) (at end (not (at_soil_sample ?p)))))

  (:durative-action drop
    :parameters (?r - rover ?s - store)
    :duration (= ?duration 1)
    :condition (and (at start (store_of ?s ?r)) (at start (full ?s)))
    :effect (and (at end (not (full ?s))) (at end (empty ?s))))

  (:durative-action communicate_image_data
    :parameters (?r - rover ?l - lander ?o - objective ?x - waypoint ?y - waypoint)
    :duration (= ?duration 2)
    :condition (and (at start (have_image ?r ?o)) (over all (at ?r ?x)) (over all (at_lander ?l ?y))
                    (over all (visible ?x ?y)))
    :effect (and (at end (communicated_image_data ?o)) (at end (memory_free ?r))))

  (:durative-action communicate_soil_data
    :parameters (?r - rover ?l - lander ?p - waypoint ?x - waypoint ?y - waypoint)
    :duration (= ?duration 2)
    :condition (and (at start (have_soil_analysis ?r ?p)) (over all (at ?r ?x)) (over all (at_lander ?l ?y))
                    (over all (visible ?x ?y)))
    :effect (at end (communicated_soil_data ?p))))
