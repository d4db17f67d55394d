; Two cities, one package across: truck, plane, truck. Optimal: 8 actions... see the test.
(define (problem logistics-2)
  (:domain logistics)
  (:objects city1 city2 - city pos1 pos2 - location apt1 apt2 - airport tru1 tru2 - truck apn1 - airplane
            pkg1 pkg2 - package)
  (:init (in-city pos1 city1) (in-city apt1 city1) (in-city pos2 city2) (in-city apt2 city2)
         (at tru1 pos1) (at tru2 pos2) (at apn1 apt1) (at pkg1 pos1) (at pkg2 apt2))
  (:goal (and (at pkg1 pos2) (at pkg2 apt1))))
