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
              front_state(R, Members, Occ, Blk) ),
            Rows).

%   A front object that is not in_front by its pose still occupies the front when a
%   place into that row failed since an action last moved it (its pose is off by
%   more than the margin, or it stands askew): then only a push can make room.
front_state(_, [], false, false).
front_state(R, [M|Ms], Occ, Blk) :-
    min_member(_-O, [M|Ms]),
    (   ( in_front(O) ; place_refused(R, O) )
    ->  Occ = true,
        ( has_manipulability(O, false) -> Blk = true ; Blk = false )
    ;   Occ = false, Blk = false
    ).

place_refused(R, O) :-
    failed_place(X, TF), row_of_x(X, R),
    \+ ( has_detection(O, action, T), T > TF ).   % seen again since, but not moved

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
%   to be pushed to the nearest row centre x = (N + 0.5)(w + G); unless a sideways
%   push of it failed and no action has moved or placed an object since (what was in
%   its way is still there: the same push would fail again).
%   Under the pose filter the push is aimed short of the centre by the pose's standard deviation
%   along x (at most half the margin, so it still ends within it): an estimate that is off must
%   not take the object past the centre into a wall or a neighbour 0 mm away.
sideways_suggestions(S) :-
    margins(MX, _),
    findall(push_sideways(O, X, Y, DX),
            ( has_pose(O, X, Y), row_of_x(X, R), row_centre(R, XE),
              DX0 is XE - X, sd_x(O, SX), abs(DX0) > MX + SX,
              \+ sideways_refused(O),
              DX is DX0 - sign(DX0)*min(SX, MX/2) ),   % aimed short (SX 0: at the centre)
            S).

%   the pose's standard deviation along x under the pose filter (0 under the paper's rule): the
%   object must be off by more than the margin by it (one sighting 13 mm off, of an object 3 mm
%   off seen from 0.7 m, sent the hand into a product that stood where it should, and pushed it
%   askew), and the push is aimed short by it
sd_x(O, S) :- ( kalman, pose_var(O, VX, _) -> S is sqrt(VX) ; S = 0.0 ).

sideways_refused(O) :-
    failed_sideways(O, TF),
    \+ ( has_detection(_, action, T), T > TF ).
