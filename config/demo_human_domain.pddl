; Demo scenario of oeg_ros: the human's model M^H of the rover in
; demo_robot_domain.pddl. Same types and actions (same parameters); what a
; person who has not worked with this rover believes differs in three ways:
;   * calibration lasts: taking an image leaves the camera calibrated;
;   * the camera memory is unlimited: taking an image neither needs nor uses
;     up free memory (sending an image frees memory, which never matters);
;   * the store never fills: sampling soil neither needs an empty store nor
;     fills it, so there is never a reason to drop a sample.

(define (domain demo_rover)
  (:requirements :strips :typing)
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

  (:action navigate
    :parameters (?r - rover ?y - waypoint ?z - waypoint)
    :precondition (and (at ?r ?y) (can_traverse ?r ?y ?z))
    :effect (and (not (at ?r ?y)) (at ?r ?z)))

  (:action calibrate
    :parameters (?r - rover ?i - camera ?t - objective ?w - waypoint)
    :precondition (and (at ?r ?w) (on_board ?i ?r) (calibration_target ?i ?t) (visible_from ?t ?w))
    :effect (calibrated ?i ?r))

  (:action take_image
    :parameters (?r - rover ?o - objective ?i - camera ?w - waypoint)
    :precondition (and (at ?r ?w) (on_board ?i ?r) (visible_from ?o ?w) (calibrated ?i ?r))
    :effect (have_image ?r ?o))

  (:action sample_soil
    :parameters (?r - rover ?s - store ?p - waypoint)
    :precondition (and (at ?r ?p) (at_soil_sample ?p) (store_of ?s ?r))
    :effect (and (have_soil_analysis ?r ?p) (not (at_soil_sample ?p))))

  (:action drop
    :parameters (?r - rover ?s - store)
    :precondition (and (store_of ?s ?r) (full ?s))
    :effect (and (not (full ?s)) (empty ?s)))

  (:action communicate_image_data
    :parameters (?r - rover ?l - lander ?o - objective ?x - waypoint ?y - waypoint)
    :precondition (and (at ?r ?x) (at_lander ?l ?y) (visible ?x ?y) (have_image ?r ?o))
    :effect (and (communicated_image_data ?o) (memory_free ?r)))

  (:action communicate_soil_data
    :parameters (?r - rover ?l - lander ?p - waypoint ?x - waypoint ?y - waypoint)
    :precondition (and (at ?r ?x) (at_lander ?l ?y) (visible ?x ?y) (have_soil_analysis ?r ?p))
    :effect (communicated_soil_data ?p)))
