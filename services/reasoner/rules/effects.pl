/*  Action effects, paper Eq. (1)-(5).
    The action intent and result (from haptics) come in; the effect on the
    objects is concluded here.
*/
:- module(effects, [push_effect/6, place_effect/4, sideways_push_effect/5]).
:- use_module(world_model).
:- use_module(spatial).

%!  push_effect(+X, +Y, +Distance, +Success, +Travel, +T)
%   A backward push (along +y) started at the object at (X, Y). Travel: for a
%   blocked push, how far the pusher got before the block stopped it (0: it was in
%   contact from the start, the paper's case).
push_effect(X, Y, Delta, Success, Travel, T) :-
    (   object_at(X, Y, O)
    ->  true
    ;   throw(error(existence_error(object_at, [X, Y]),
                    context(push_effect/6, 'no known object within the pose error margin of the push start')))
    ),
    (   Success == false
    ->  % The chain moved by Travel before it met the block (Eq. (3)-(5) for that
        % distance); then Eq. (2): the pose stays, the object is not manipulable.
        (   Travel > 0.001     % more than the filter's lag (a sample or two at 4 cm/s)
        ->  push_chain(O, Travel, T, Moved),
            keep_behind_back(Moved)
        ;   true
        ),
        set_asserted_manipulability(O, false),
        ( kalman -> close_chain(O, T) ; true )
    ;   % Eq. (3)-(5): the pushed object and every object it reaches move.
        push_chain(O, Delta, T, Moved),
        keep_behind_back(Moved),
        set_asserted_manipulability(O, true)
    ).

%!  close_chain(+O, +T)
%   Under the pose filter a blocked push says more than Eq. (2): what stops a push in a lane is
%   the chain from O to the back wall, in contact. So the lane holds N = round((SD - D/2 - Y)/D) + 1
%   objects from O back, the k-th at SD - D/2 - (N - 1 - k) D. The known objects behind O (in
%   order) take the nearest of those slots (and its pose, when theirs is off it by more than half
%   the margin); each slot left is an inferred object at the row's centre. Where the gaps between
%   poses that are each off by a few millimetres add up to no whole number of objects
%   (Eq. (9)-(10) then infer nothing), the chain still does.
%   Nothing is concluded when O, or a known object behind it, stands farther from the chain's
%   slots than its pose can be off (something else is there), when the model holds more objects
%   in the lane than the chain, or when an object of another lane is in the way (the
%   observations decide).
close_chain(O, T) :-
    has_pose(O, X, Y), shelf(_, SD, _, _), object_dims(_, D), margins(_, MY),
    Last is max(0, round((SD - D/2 - Y) / D)),   % the chain's last slot: N - 1
    Y0 is SD - D/2 - Last*D,
    findall(YP-P, (behind_at(O, X, Y, P), has_pose(P, _, YP)), Ps0),
    keysort(Ps0, Ps), pairs_values(Ps, Chain),
    length(Ps, M),
    (   M =< Last, abs(Y0 - Y) =< 2*MY   % O is where a chain of N ends, within the margin twice
    ->  take_slots(Ps, 0, Last, Y0, D, Taken),
        row_of_x(X, R), row_centre(R, XC),
        findall(XC-YK, ( between(1, Last, K), \+ memberchk(K-_-_, Taken), YK is Y0 + K*D ), Inferred),
        findall(XP-YK, ( member(_-P-YK, Taken), has_pose(P, XP, _) ), Moved),
        append([X-Y0|Moved], Inferred, Poses),
        (   forall(member(_-P-YK, Taken), within_its_error(P, YK, MY)),
            forall(member(XN-YN, Poses), \+ clashes(XN, YN, [O|Chain]))
        ->  to_slot(O, Y0, MY),
            forall(member(_-P-YK, Taken), to_slot(P, YK, MY)),
            forall(member(XN-YN, Inferred), new_object(XN, YN, inference, T, _))
        ;   true  % a known object too far from its slot, or another lane's in the way
        )
    ;   true
    ).

%   a known object may take a slot as far from its pose as the pose may be off: twice the margin,
%   or three standard deviations
within_its_error(P, Y, MY) :-
    has_pose(P, _, YP),
    ( pose_var(P, _, VY) -> true ; VY = 0.0 ),
    abs(YP - Y) =< max(2*MY, 3*sqrt(VY)).

%   a known object off its slot by more than half the margin is moved to it; nearer, its pose
%   stays (products are not all exactly one depth deep: a pose seen well says more). Either way
%   its depth is now known as well as the arm's own actions tell (a chain in contact): a later
%   sighting 15 mm too deep (the back of a row, seen from 0.6 m) pulled a slot-1 object out of
%   its slot and left it there once hidden.
to_slot(P, Y, MY) :-
    has_pose(P, X, YP),
    ( abs(YP - Y) > MY/2 -> set_pose(P, X, Y) ; true ),
    take_pose_var(P, VX, VY),
    place_noise(S), VY1 is min(VY, S**2),
    assertz(pose_var(P, VX, VY1)).

%   K-P-YK: the slot K (at YK) each known object P behind takes, in order: the nearest one after
%   the one before it, leaving room for the ones after it up to the last slot.
take_slots([], _, _, _, _, []).
take_slots([YP-P|Ps], Prev, Last, Y0, D, [K-P-YK|Ks]) :-
    length(Ps, Left),
    K is min(max(round((YP - Y0) / D), Prev + 1), Last - Left),
    YK is Y0 + K*D,
    take_slots(Ps, K, Last, Y0, D, Ks).

%!  object_at(+X, +Y, -O)  the known object nearest to (X, Y), within the margin.
object_at(X, Y, O) :-
    margins(MX, MY),
    findall(Dist-O0,
            ( has_pose(O0, XO, YO),
              abs(XO - X) =< MX, abs(YO - Y) =< MY,
              Dist is (XO - X)**2 + (YO - Y)**2 ),
            L),
    L \== [],
    min_member(_-O, L).

%   push(O, Delta) of Eq. (4)/(5): O moves by Delta; an object P behind O that the
%   front face of O would pass (y + d + Delta > Y_p) is pushed by y + d + Delta - Y_p.
%   Moved lists the objects moved so far (each moves once: a pusher that has
%   passed its old place must not be found behind the object it pushes).
push_chain(O, Delta, T, Moved) :-
    push_chain(O, Delta, T, [], Moved).

push_chain(O, Delta, T, Moved0, Moved) :-
    has_pose(O, X, Y),
    Y1 is Y + Delta,
    set_pose(O, X, Y1),
    widen(O, 0.0, Delta),
    add_detection(O, action, T),
    findall(YP-P, (behind_at(O, X, Y, P), \+ memberchk(P, Moved0), has_pose(P, _, YP)), Ps0),
    keysort(Ps0, Ps),
    object_dims(_, D),
    push_reached(Ps, Y1, D, T, [O|Moved0], Moved).

behind_at(O, X, Y, P) :-
    has_pose(P, XP, YP), P \== O, YP > Y,
    object_dims(W, _), margins(MX, _), abs(XP - X) < W - MX.

push_reached([], _, _, _, Moved, Moved).
push_reached([_-P|Ps], Y1, D, T, Moved0, Moved) :-
    (   memberchk(P, Moved0)
    ->  Moved1 = Moved0                 % already moved further down the chain
    ;   has_pose(P, _, YP),
        Y1 + D > YP
    ->  Delta is Y1 + D - YP,
        push_chain(P, Delta, T, Moved0, Moved1),
        set_asserted_manipulability(P, true)
    ;   Moved1 = Moved0
    ),
    push_reached(Ps, Y1, D, T, Moved1, Moved).

%   The world reported success, so the chain fits: an object that the intent would
%   take past the back stops there, and the ones in front of it close up.
keep_behind_back(Moved) :-
    shelf(_, SD, _, _), object_dims(_, D),
    findall(YM-M, (member(M, Moved), has_pose(M, _, YM)), L0),
    sort(0, @>=, L0, L),
    Limit is SD - D/2,
    clamp_chain(L, Limit, D).

clamp_chain([], _, _).
clamp_chain([Y-M|T], Limit, D) :-
    (   Y > Limit
    ->  has_pose(M, X, _), set_pose(M, X, Limit), Next is Limit - D
    ;   Next is Y - D
    ),
    clamp_chain(T, Next, D).

%!  place_effect(+X, +Y, +Success, +T)  a new object from the supply at (X, Y).
place_effect(X, Y, Success, T) :-
    (   Success == false
    ->  % the arm found the slot taken: remembered until the row's front object moves
        assertz(failed_place(X, T))
    ;   new_object(X, Y, action, T, _)
    ).

%!  sideways_push_effect(+X, +Y, +DX, +Success, +T)  moves the object along x.
sideways_push_effect(X, Y, DX, Success, T) :-
    (   object_at(X, Y, O)
    ->  true
    ;   throw(error(existence_error(object_at, [X, Y]),
                    context(sideways_push_effect/5, 'no known object within the pose error margin of the push start')))
    ),
    (   Success == false
    ->  % something is in the way (say, a neighbour standing askew too): not suggested
        % again until an action has moved or placed an object (shelf.pl)
        assertz(failed_sideways(O, T))
    ;   retractall(failed_sideways(O, _)),
        has_pose(O, XO, YO), X1 is XO + DX,
        set_pose(O, X1, YO),
        widen(O, DX, 0.0),
        add_detection(O, action, T),
        % its lane changed: what was known about pushing it back no longer holds
        clear_asserted_manipulability(O)
    ).
