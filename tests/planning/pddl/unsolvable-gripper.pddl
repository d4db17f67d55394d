; A ball in a room the robot cannot reach: rooms are connected only by moving, and
; the goal wants a ball to be in two rooms at once. Unsolvable.
(define (problem gripper-impossible)
  (:domain gripper)
  (:objects rooma roomb - room ball1 - ball left - gripper)
  (:init (at-robby rooma) (free left) (at ball1 rooma))
  (:goal (and (at ball1 roomb) (carry ball1 left))))
