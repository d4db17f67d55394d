/*  Manipulability propagation, paper Eq. (6)-(8).
    prop_back(O):  O is not manipulable, at the back, or has directly behind it
                   an object with prop_back (the block spreads to the front);
    prop_front(O): O is not manipulable or has directly in front of it an object
                   with prop_front (the block spreads to the back);
    either one makes O not manipulable (Eq. 6).
    "Not manipulable" at the start is the evidence of a failed push.
*/
:- module(manipulability, [propagate_manipulability/1]).
:- use_module(world_model).
:- use_module(spatial).

%!  propagate_manipulability(+Pairs)
%   Recomputes has_manipulability/2 for every object from the evidence;
%   Pairs are the lane pairs of spatial:lane_pairs/1.
propagate_manipulability(Pairs) :-
    contact_edges(Pairs, Edges),          % Front-Back, Back directly behind Front
    findall(O, asserted_manipulability(O, false), Blocked),
    findall(O, (has_pose(O,_,_), at_back(O)), AtBack),
    append(Blocked, AtBack, BackSeeds),
    % prop_back spreads from an object to the one directly in front of it
    findall(B-F, member(F-B, Edges), ToFront),
    closure(BackSeeds, ToFront, PropBack),
    % prop_front spreads from an object to the one directly behind it
    closure(Blocked, Edges, PropFront),
    ord_union(PropBack, PropFront, NotManipulable),
    retractall(has_manipulability(_, _)),
    forall(has_pose(O, _, _),
           ( ord_memberchk(O, NotManipulable) -> assertz(has_manipulability(O, false))
           ; asserted_manipulability(O, true)  -> assertz(has_manipulability(O, true))
           ; assertz(has_manipulability(O, unknown))
           )).

contact_edges(Pairs, Edges) :-
    findall(F-B,
            ( member(A-C, Pairs),
              ( directly_behind(A, C) -> F = A, B = C
              ; directly_behind(C, A) -> F = C, B = A ) ),
            Edges).

%!  closure(+Seeds, +Edges, -Reached)  the ordered set reachable from Seeds.
closure(Seeds, Edges, Reached) :-
    list_to_ord_set(Seeds, S0),
    edges_assoc(Edges, Succ),
    walk(S0, Succ, S0, Reached).

edges_assoc(Edges, Assoc) :-
    msort(Edges, Sorted),
    group_pairs_by_key(Sorted, Groups),
    list_to_assoc(Groups, Assoc).

walk([], _, Seen, Seen).
walk([O|Queue], Succ, Seen0, Seen) :-
    (   get_assoc(O, Succ, Next0) -> list_to_ord_set(Next0, Next) ; Next = [] ),
    ord_subtract(Next, Seen0, New),
    ord_union(Seen0, New, Seen1),
    append(Queue, New, Queue1),
    walk(Queue1, Succ, Seen1, Seen).
