; The row abstraction with numeric fluents, as the thesis wrote it for Metric-FF
; through ROSPlan (Sec. 3.4): per row a count and a capacity; the goal per row is
; count = capacity or (front occupied and blocked). For Metric-FF or ENHSP; the
; syrepoe planner reads the STRIPS encoding (rows.pddl).
(define (domain shelf-rows-numeric)
  (:requirements :strips :typing :negative-preconditions :numeric-fluents :disjunctive-preconditions)
  (:types row)
  (:predicates (front-occupied ?r - row) (front-blocked ?r - row))
  (:functions (count ?r - row) (capacity ?r - row) (total-cost))
  (:action place
    :parameters (?r - row)
    :precondition (and (not (front-occupied ?r)) (< (count ?r) (capacity ?r)))
    :effect (and (front-occupied ?r) (increase (count ?r) 1) (increase (total-cost) 1)))
  (:action push
    :parameters (?r - row)
    :precondition (and (front-occupied ?r) (not (front-blocked ?r)) (< (count ?r) (capacity ?r)))
    :effect (and (not (front-occupied ?r)) (increase (total-cost) 1))))
