/*  Shelf-level conclusions: the row abstraction for the planner (thesis Sec. 3.4),
    shelf done (thesis Eq. 3.1) and sideways-push suggestions (thesis Eq. 3.2).
*/
:- module(shelf, [row_states/1, shelf_done/0, sideways_suggestions/1]).
:- use_module(world_model).
:- use_module(spatial).

%!  row_states(-Rows)  [row(Index, CentreX, Count, Capacity, FrontOccupied, FrontBlocked)]
%   FrontOccupied: the row's front object is in_front (y < one object depth);
%   FrontBlocked: that object is not manipulable.
row_states(Rows) :-
    shelf_rows(K), row_capacity(Cap), K1 is K - 1,
    findall(R-(Y-O), (has_pose(O, X, Y), row_of_x(X, R)), L0),
    keysort(L0, L),
    group_pairs_by_key(L, Groups),
    findall(row(R, XC, N, Cap, Occ, Blk),
            ( between(0, K1, R), row_centre(R, XC),
              ( memberchk(R-Members, Groups) -> true ; Members = [] ),
              length(Members, N),
              front_state(Members, Occ, Blk) ),
            Rows).

front_state([], false, false).
front_state([M|Ms], Occ, Blk) :-
    min_member(_-O, [M|Ms]),
    (   in_front(O)
    ->  Occ = true,
        ( has_manipulability(O, false) -> Blk = true ; Blk = false )
    ;   Occ = false, Blk = false
    ).

%!  shelf_done
%   Eq. (3.1) as the text explains it: the world model holds as many objects as
%   the shelf's capacity, or no action can change the shelf any more: the front
%   of every row is occupied and every front object is not manipulable.
shelf_done :-
    shelf(_, _, C, _), object_count(N), N >= C, !.
shelf_done :-
    row_states(Rows),
    forall(member(row(_, _, _, _, Occ, Blk), Rows), (Occ == true, Blk == true)).

%!  sideways_suggestions(-S)  [push_sideways(O, X, Y, DX)]
%   Eq. (3.2): an object that is not in a row (beyond the pose error margin) is
%   to be pushed to the nearest row centre x = (N + 0.5)(w + G).
sideways_suggestions(S) :-
    margins(MX, _),
    findall(push_sideways(O, X, Y, DX),
            ( has_pose(O, X, Y), row_of_x(X, R), row_centre(R, XE),
              DX is XE - X, abs(DX) > MX ),
            S).
