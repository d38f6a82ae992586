; Demo scenario of oeg_ros: the robot's model M^R of a small planetary rover.
;
; The rover drives along waypoints, takes images of objectives with a camera
; and analyses soil samples, and sends everything to a lander. Three things
; about the rover are easy to get wrong:
;   * the camera loses its calibration with every image it takes;
;   * the camera memory holds one image: taking an image needs free memory
;     and fills it, sending the image to the lander frees it again;
;   * the sample store holds one sample: sampling needs an empty store and
;     fills it, dropping the sample empties it again.
; demo_human_domain.pddl is what a person watching the rover believes.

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
    :precondition (and (at ?r ?w) (on_board ?i ?r) (visible_from ?o ?w)
                       (calibrated ?i ?r) (memory_free ?r))
    :effect (and (have_image ?r ?o) (not (calibrated ?i ?r)) (not (memory_free ?r))))

  (:action sample_soil
    :parameters (?r - rover ?s - store ?p - waypoint)
    :precondition (and (at ?r ?p) (at_soil_sample ?p) (store_of ?s ?r) (empty ?s))
    :effect (and (have_soil_analysis ?r ?p) (not (at_soil_sample ?p))
                 (not (empty ?s)) (full ?s)))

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
