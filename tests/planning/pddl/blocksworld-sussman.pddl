; Sussman's anomaly: C on A; goal A on B on C. Optimal: 6 actions.
(define (problem sussman)
  (:domain blocksworld)
  (:objects a b c - block)
  (:init (on c a) (ontable a) (ontable b) (clear c) (clear b) (handempty))
  (:goal (and (on a b) (on b c))))
