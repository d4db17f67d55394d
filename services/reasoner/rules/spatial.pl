/*  Spatial relations between objects and the shelf (thesis Sec. 3.3: "a Prolog
    module for spatial relations"). All comparisons allow the pose error margin.
*/
:- module(spatial,
          [ same_lane/2, directly_behind/2, behind/2, right_of/2, in_contact/2,
            intersect/2, at_back/1, in_front/1, lane_pairs/1, pairs_within/2,
            neighbour_map/2, neighbours/3, visible_fraction/3, row_of_x/2, row_centre/2, clashes/3
          ]).
:- use_module(world_model).

%!  same_lane(+A, +B)
%   A and B overlap sideways by more than the margin: pushing one backwards
%   would meet the other.
same_lane(A, B) :-
    has_pose(A, XA, _), has_pose(B, XB, _), A \== B,
    object_dims(W, _), margins(MX, _),
    abs(XA - XB) < W - MX.

%!  directly_behind(+Front, ?Back)  Back is behind Front, in contact (within the margin).
directly_behind(F, B) :-
    has_pose(F, _, YF), has_pose(B, _, YB), F \== B,
    YB > YF, same_lane(F, B),
    object_dims(_, D), margins(_, MY),
    YB - YF =< D + MY.

%!  behind(+A, ?B)  B is somewhere behind A in A's lane.
behind(A, B) :-
    has_pose(A, _, YA), has_pose(B, _, YB), A \== B, YB > YA, same_lane(A, B).

%!  right_of(+A, ?B)  B is to the right of A, clear of A's lane.
right_of(A, B) :-
    has_pose(A, XA, _), has_pose(B, XB, _), A \== B,
    object_dims(W, _), margins(MX, _),
    XB - XA >= W - MX.

%!  in_contact(+A, ?B)  faces touching, front/back or side by side (within the margin).
in_contact(A, B) :-
    has_pose(A, XA, YA), has_pose(B, XB, YB), A \== B,
    object_dims(W, D), margins(MX, MY),
    DX is abs(XA - XB), DY is abs(YA - YB),
    (   DX < W - MX, abs(DY - D) =< MY
    ;   DY < D - MY, abs(DX - W) =< MX
    ), !.

%!  intersect(+A, +B)  the two poses cannot both be right: they overlap by more
%   than the pose error margin in both directions (a geometric conflict).
intersect(A, B) :-
    has_pose(A, XA, YA), has_pose(B, XB, YB), A \== B,
    object_dims(W, D), margins(MX, MY),
    abs(XA - XB) < W - MX, abs(YA - YB) < D - MY.

%!  clashes(+X, +Y, +Except)  an object of the model, other than those in Except, that an
%   object at (X, Y) would intersect (as intersect/2).
clashes(X, Y, Except) :-
    object_dims(W, D), margins(MX, MY),
    has_pose(Q, XQ, YQ), \+ memberchk(Q, Except),
    abs(XQ - X) < W - MX, abs(YQ - Y) < D - MY, !.

at_back(O) :-
    has_pose(O, _, Y), shelf(_, SD, _, _), object_dims(_, D), margins(_, MY),
    Y >= SD - D/2 - MY.

%   thesis in_front: the object is less than one object depth from the front, i.e.
%   there is no room for another object in front of it: its front face (y - d/2) is
%   nearer than d, less the pose error margin (a place nudges an object that close).
in_front(O) :- has_pose(O, _, Y), object_dims(_, D), margins(_, MY), Y - D/2 < D - MY.

%!  lane_pairs(-Pairs)  all pairs A-B (A before B in x order) that share a lane;
%   a sweep over x so a large shelf costs n*k, not n^2.
lane_pairs(Pairs) :-
    object_dims(W, _), margins(MX, _), Reach is W - MX,
    pairs_within(Reach, Pairs).

%!  pairs_within(+Reach, -Pairs)  all pairs A-B whose x differ by less than Reach.
pairs_within(Reach, Pairs) :-
    findall(X-(O-Y), has_pose(O, X, Y), L0), keysort(L0, L),
    sweep(L, Reach, Pairs, []).

sweep([], _, P, P).
sweep([X-(O-_)|Rest], Reach, P0, P) :-
    close_to(Rest, X, Reach, O, P0, P1),
    sweep(Rest, Reach, P1, P).

close_to([], _, _, _, P, P).
close_to([X1-(O1-_)|Rest], X, Reach, O, P0, P) :-
    (   X1 - X < Reach
    ->  P0 = [O-O1|P1], close_to(Rest, X, Reach, O, P1, P)
    ;   P0 = P
    ).

%!  neighbour_map(+Pairs, -Map)  an assoc from each object to its partners in Pairs.
neighbour_map(Pairs, Map) :-
    findall(A-B, (member(A-B, Pairs) ; member(B-A, Pairs)), Directed),
    msort(Directed, Sorted),
    group_pairs_by_key(Sorted, Groups),
    list_to_assoc(Groups, Map).

neighbours(Map, O, Ns) :- ( get_assoc(O, Map, Ns) -> true ; Ns = [] ).

%!  visible_fraction(+O, +Candidates, -F)
%   The part of O's front face that a view straight from the open front sees,
%   given the other objects of the model in front of it (thesis Sec. 4.3.2);
%   Candidates holds every object that could stand in front of it (x closer than w).
visible_fraction(O, Candidates, F) :-
    has_pose(O, X, Y), object_dims(W, D), margins(_, MY),
    L is X - W/2, R is X + W/2,
    findall(S-E,
            ( member(P, Candidates), has_pose(P, XP, YP), P \== O,
              Y - YP >= D - MY,
              S0 is max(L, XP - W/2), E0 is min(R, XP + W/2), S0 < E0,
              S = S0, E = E0 ),
            Is),
    msort(Is, Sorted),
    covered(Sorted, L, 0.0, C),
    F is max(0.0, 1.0 - C / W).

covered([], _, C, C).
covered([S-E|T], Reached, C0, C) :-
    S1 is max(S, Reached),
    (   E > S1 -> C1 is C0 + E - S1, R1 = E ; C1 = C0, R1 = Reached ),
    covered(T, R1, C1, C).

%!  row_of_x(+X, -Row)  the nearest row (0 = leftmost).
row_of_x(X, Row) :-
    row_pitch(P), shelf_rows(K),
    Row is max(0, min(K - 1, floor(X / P))).

row_centre(Row, X) :-
    row_pitch(P), shelf(SW, _, _, _), object_dims(W, _),
    X is min((Row + 0.5) * P, SW - W/2).
