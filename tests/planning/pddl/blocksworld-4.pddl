; Reverse a tower of four: optimal 8 actions... d c b a -> a b c d (a on b on c on d).
(define (problem reverse-4)
  (:domain blocksworld)
  (:objects a b c d - block)
  (:init (ontable d) (on c d) (on b c) (on a b) (clear a) (handempty))
  (:goal (and (on d c) (on c b) (on b a))))
