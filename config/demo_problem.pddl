; Demo scenario of oeg_ros: one mission, shared by the robot's and the human's model.
;
; A single track runs from waypoint0 to waypoint5; the lander (waypoint6) can
; only be reached by radio from waypoint5, at the far end of the track.
;
;   waypoint0 - waypoint1 - waypoint2 - waypoint3 - waypoint4 - waypoint5 ))) lander0
;   start       objective1  soil        soil        objective2  radio
;   target0                                         target0
;
; The rover must send two images and two soil analyses. Someone who thinks
; that the calibration lasts, that the camera memory is unlimited and that
; the store never fills expects one trip out with one calibration and no drop
; (14 actions). The rover needs 18 (optimal, and the same up to the order of
; a few steps): it drops the first sample before taking the second, drives on
; to the radio spot with the second image not yet taken (the memory holds the
; first one), comes back, recalibrates and takes it. Each of these surprises
; comes at a different step, so an online explanation says each one when it
; is needed, not all at once before the start.

(define (problem demo_rover_mission)
  (:domain demo_rover)
  (:objects
    rover0 - rover
    store0 - store
    camera0 - camera
    lander0 - lander
    waypoint0 waypoint1 waypoint2 waypoint3 waypoint4 waypoint5 waypoint6 - waypoint
    target0 objective1 objective2 - objective)

  (:init
    (at rover0 waypoint0)
    (at_lander lander0 waypoint6)
    (visible waypoint5 waypoint6)

    (can_traverse rover0 waypoint0 waypoint1) (can_traverse rover0 waypoint1 waypoint0)
    (can_traverse rover0 waypoint1 waypoint2) (can_traverse rover0 waypoint2 waypoint1)
    (can_traverse rover0 waypoint2 waypoint3) (can_traverse rover0 waypoint3 waypoint2)
    (can_traverse rover0 waypoint3 waypoint4) (can_traverse rover0 waypoint4 waypoint3)
    (can_traverse rover0 waypoint4 waypoint5) (can_traverse rover0 waypoint5 waypoint4)

    (on_board camera0 rover0)
    (calibration_target camera0 target0)
    (visible_from target0 waypoint0)
    (visible_from target0 waypoint4)
    (visible_from objective1 waypoint1)
    (visible_from objective2 waypoint4)
    (memory_free rover0)

    (store_of store0 rover0)
    (empty store0)
    (at_soil_sample waypoint2)
    (at_soil_sample waypoint3))

  (:goal (and
    (communicated_image_data objective1)
    (communicated_image_data objective2)
    (communicated_soil_data waypoint2)
    (communicated_soil_data waypoint3))))
