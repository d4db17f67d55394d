; The row abstraction of a shelf (thesis Sec. 3.4, Eq. 3.3-3.4) in STRIPS.
; Each row keeps the number of objects it holds, whether its front spot is
; occupied, and whether the object there is blocked (not manipulable). Counts are
; objects c0..cM with a successor relation; (less ?a ?b) is a < b.
;   place (Eq. 3.3): onto a free front spot; the row holds one more object.
;   push  (Eq. 3.4): the front object, when not blocked and the row is not full,
;                    goes one object depth back; the front spot is free again.
; Every action costs 1: the metric is the number of actions.
(define (domain shelf-rows)
  (:requirements :strips :typing :negative-preconditions :action-costs)
  (:types row count)
  (:predicates (holds ?r - row ?n - count)
               (next ?n ?n1 - count)
               (less ?n ?m - count)
               (capacity ?r - row ?m - count)
               (front-occupied ?r - row)
               (front-blocked ?r - row))
  (:functions (total-cost) - number)
  (:action place
    :parameters (?r - row ?n ?n1 - count)
    :precondition (and (not (front-occupied ?r)) (holds ?r ?n) (next ?n ?n1))
    :effect (and (front-occupied ?r) (not (holds ?r ?n)) (holds ?r ?n1) (increase (total-cost) 1)))
  (:action push
    :parameters (?r - row ?n ?m - count)
    :precondition (and (front-occupied ?r) (not (front-blocked ?r)) (holds ?r ?n) (capacity ?r ?m) (less ?n ?m))
    :effect (and (not (front-occupied ?r)) (increase (total-cost) 1))))
