; The row abstraction (rows.pddl) in plain STRIPS with typing only, for planners
; without negative preconditions or action costs (e.g. pyperplan): the negated
; facts are explicit complements, and every action costs 1 by default.
(define (domain shelf-rows-plain)
  (:requirements :strips :typing)
  (:types row count)
  (:predicates (holds ?r - row ?n - count)
               (next ?n ?n1 - count)
               (less ?n ?m - count)
               (capacity ?r - row ?m - count)
               (front-occupied ?r - row)
               (front-free ?r - row)
               (front-unblocked ?r - row))
  (:action place
    :parameters (?r - row ?n ?n1 - count)
    :precondition (and (front-free ?r) (holds ?r ?n) (next ?n ?n1))
    :effect (and (front-occupied ?r) (not (front-free ?r)) (not (holds ?r ?n)) (holds ?r ?n1)))
  (:action push
    :parameters (?r - row ?n ?m - count)
    :precondition (and (front-occupied ?r) (front-unblocked ?r) (holds ?r ?n) (capacity ?r ?m) (less ?n ?m))
    :effect (and (not (front-occupied ?r)) (front-free ?r))))
