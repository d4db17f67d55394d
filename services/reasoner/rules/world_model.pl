/*  The world model of the shelf currently worked on (thesis Sec. 3.2.2).

    Every object is an individual of the ontology class Object; the dynamic
    predicates below mirror its properties (ontology/syrepoe.ttl):
      has_pose/3             hasPose -> Pose(hasXCoordinate, hasYCoordinate)
      has_detection/3        hasDetection -> Detection(hasDetectionMethod, hasTimePoint)
      asserted_manipulability/2  what an action showed (a failed push: false,
                             a successful one: true); the evidence
      has_manipulability/2   hasManipulability -> Manipulability(hasBackManipulability),
                             derived from the evidence by the rules after every update
    Units are metres and seconds; shelf frame: origin at the front-left corner,
    x to the right, y from the open front to the back; a pose is the object's
    geometric centre.
*/
:- module(world_model,
          [ shelf/4, object_type/4, pose_margin/1,
            has_pose/3, has_detection/3, asserted_manipulability/2,
            has_manipulability/2, failed_place/2, failed_sideways/2, remembered/3, visit_verdict/3,
            pose_var/3, existence/2, pose_filter/7, set_pose_filter/7, kalman/0, place_noise/1, widen/3, take_pose_var/3, set_uncertainty/4,
            configure/7, clear_objects/0,
            object_dims/2, margins/2, shelf_rows/1, row_capacity/1, row_pitch/1,
            new_object/5, remove_object/1, set_pose/3, add_detection/3,
            set_asserted_manipulability/2, clear_asserted_manipulability/1,
            latest_detection/3, method_rank/2, object_number/2, object_list/1, object_count/1
          ]).

:- dynamic shelf/4.                    % shelf(Width, Depth, Capacity, InterRowDistance)
:- dynamic object_type/4.              % object_type(Name, Width, Depth, Height)
:- dynamic pose_margin/1.              % fraction of the object dimensions
:- dynamic has_pose/3.                 % has_pose(Object, X, Y)
:- dynamic has_detection/3.            % has_detection(Object, Method, Time), latest per method
:- dynamic asserted_manipulability/2.  % asserted_manipulability(Object, true|false)
:- dynamic has_manipulability/2.       % has_manipulability(Object, true|false|unknown)
:- dynamic next_object_id/1.
:- dynamic failed_place/2.              % failed_place(X, Time): a place at x = X found its slot taken
:- dynamic failed_sideways/2.           % failed_sideways(Object, Time): a sideways push of it did not move it
:- dynamic remembered/3.                % remembered(Object, X, Y): a stored belief not yet reconciled (interference.pl)
:- dynamic visit_verdict/3.             % visit_verdict(Object, Verdict, Reason): what the reconciliation decided
:- dynamic pose_var/3.                  % pose_var(Object, VarX, VarY): the pose's variance per axis, m^2 (thesis Sec. 5.2)
:- dynamic existence/2.                 % existence(Object, P): the probability that the object is there
:- dynamic pose_filter/7.               % pose_filter(Mode, SightNoise, PushNoise, PlaceNoise, Threshold, MissRate, SpuriousRate)

%   The pose filter (set_pose_filter/7 from the reasoner's settings): Mode kalman or last (the
%   paper's rule); SightNoise: a seen pose's standard deviation per axis at 1 m from the camera
%   (m); PushNoise: the standard deviation a push adds, a share of its distance; PlaceNoise: a
%   placed object's standard deviation per axis (m: the arm's precision); a belief whose
%   existence falls below Threshold goes; MissRate and SpuriousRate: the sensing model's.
pose_filter(last, 0.004, 0.1, 0.002, 0.2, 0.0, 0.0).

set_pose_filter(Mode, Sight, Push, Place, Threshold, Miss, Spurious) :-
    must_be(oneof([kalman, last]), Mode),
    retractall(pose_filter(_, _, _, _, _, _, _)),
    assertz(pose_filter(Mode, Sight, Push, Place, Threshold, Miss, Spurious)).

kalman :- pose_filter(kalman, _, _, _, _, _, _).

%!  place_noise(-S)  the standard deviation per axis of a pose the arm's own action gives (m).
place_noise(S) :- pose_filter(_, _, _, S, _, _, _).

%!  configure(+W, +D, +Capacity, +Gap, +TypeName, +ObjW-ObjD-ObjH, +Margin)
%   Starts a new world model for a shelf: the thesis keeps no memory of
%   objects when it (re)starts on a shelf.
configure(W, D, C, G, Type, OW-OD-OH, Margin) :-
    retractall(shelf(_,_,_,_)), retractall(object_type(_,_,_,_)),
    retractall(pose_margin(_)),
    assertz(shelf(W, D, C, G)),
    assertz(object_type(Type, OW, OD, OH)),
    assertz(pose_margin(Margin)),
    clear_objects.

clear_objects :-
    retractall(has_pose(_,_,_)), retractall(has_detection(_,_,_)),
    retractall(asserted_manipulability(_,_)), retractall(has_manipulability(_,_)),
    retractall(failed_place(_,_)), retractall(failed_sideways(_,_)),
    retractall(remembered(_,_,_)), retractall(visit_verdict(_,_,_)),
    retractall(pose_var(_,_,_)), retractall(existence(_,_)),
    retractall(next_object_id(_)), assertz(next_object_id(1)).

object_dims(W, D) :- object_type(_, W, D, _).

%!  margins(-MX, -MY)  the pose error margin along x and y, in metres.
margins(MX, MY) :- pose_margin(F), object_dims(W, D), MX is F*W, MY is F*D.

%   Rows are lanes of width w + G; row N is centred at x = (N + 0.5)(w + G), the last one
%   no closer to its wall than w/2 (no gap needed there: shared/messages.py ShelfSpec).
row_pitch(P) :- object_dims(W, _), shelf(_, _, _, G), P is W + G.
shelf_rows(K) :- shelf(SW, _, _, G), row_pitch(P), K is max(1, floor((SW + G)/P + 1.0e-9)).
row_capacity(R) :- shelf(_, SD, _, _), object_dims(_, D), R is floor(SD/D + 1.0e-9).

new_object(X, Y, Method, T, O) :-
    retract(next_object_id(N)), N1 is N + 1, assertz(next_object_id(N1)),
    format(atom(O), 'object_~d', [N]),
    assertz(has_pose(O, X, Y)),
    assertz(has_detection(O, Method, T)),
    assertz(has_manipulability(O, unknown)),
    % a place puts an object where the arm let go of it (PlaceNoise); an inference within half
    % the margin; a sighting sets its own
    margins(MX, MY),
    ( Method == action -> place_noise(S), VX is S**2, VY = VX ; VX is (MX/2)**2, VY is (MY/2)**2 ),
    ( Method == inference -> P = 0.9 ; P = 1.0 ),
    set_uncertainty(O, VX, VY, P).

remove_object(O) :-
    retractall(has_pose(O,_,_)), retractall(has_detection(O,_,_)), retractall(failed_sideways(O,_)),
    retractall(asserted_manipulability(O,_)), retractall(has_manipulability(O,_)),
    retractall(pose_var(O,_,_)), retractall(existence(O,_)).

%!  set_uncertainty(+O, +VarX, +VarY, +P)  the pose's variance and the probability of existence.
set_uncertainty(O, VX, VY, P) :-
    retractall(pose_var(O,_,_)), retractall(existence(O,_)),
    assertz(pose_var(O, VX, VY)), assertz(existence(O, P)).

%!  widen(+O, +DX, +DY)  a push of O by (DX, DY): its pose is less certain by PushNoise of the distance.
widen(O, DX, DY) :-
    pose_filter(_, _, K, _, _, _, _),
    take_pose_var(O, VX, VY),
    VX1 is VX + (K*DX)**2, VY1 is VY + (K*DY)**2,
    assertz(pose_var(O, VX1, VY1)).

%!  take_pose_var(+O, -VX, -VY)  O's variance, retracted (to be asserted anew); half the margin
%   squared where it has none.
take_pose_var(O, VX, VY) :-
    (   retract(pose_var(O, VX, VY))
    ->  true
    ;   margins(MX, MY), VX is (MX/2)**2, VY is (MY/2)**2
    ).

set_pose(O, X, Y) :- retract(has_pose(O,_,_)), !, assertz(has_pose(O, X, Y)).

%   One detection per method is kept (the latest): enough to say how and when an
%   object was last seen, inferred or moved, and bounded over a long episode.
add_detection(O, Method, T) :-
    retractall(has_detection(O, Method, _)), assertz(has_detection(O, Method, T)).

set_asserted_manipulability(O, V) :-
    retractall(asserted_manipulability(O, _)), assertz(asserted_manipulability(O, V)).
clear_asserted_manipulability(O) :- retractall(asserted_manipulability(O, _)).

method_rank(inference, 1).
method_rank(action, 2).
method_rank(sight, 3).

%!  latest_detection(+O, -Method, -T)
%   The latest detection; at equal times sight outranks action outranks inference.
latest_detection(O, Method, T) :-
    findall(T0-R0-M0, (has_detection(O, M0, T0), method_rank(M0, R0)), L),
    max_member(T-_-Method, L).

%!  object_list(-Objects)  [O-X-Y, ...] ordered by object id number.
object_list(Os) :-
    findall(N-(O-X-Y), (has_pose(O, X, Y), object_number(O, N)), L),
    keysort(L, S), pairs_values(S, Os).

object_number(O, N) :- atom_concat(object_, A, O), atom_number(A, N).

object_count(N) :- aggregate_all(count, has_pose(_,_,_), N).
