/*  Occluded-object inference, paper Eq. (9)-(10).
    A non-manipulable object O that is not at the back and has no object directly
    behind it must be blocked by something unseen: a block between O's back face
    and the next thing behind it in its lane. The paper takes that to be the back
    of the shelf; here it is also a known object further back (the case the
    paper's simplified equations leave out). If the block fits an integer number
    N >= 1 of objects (within twice the pose error margin: the gap lies between two
    poses, each known within the margin), N objects are asserted in it, in contact,
    with an 'inference' detection.
*/
:- module(inference, [infer_occluded/3]).
:- use_module(world_model).
:- use_module(spatial).

%!  infer_occluded(+T, +Pairs, -Added)  asserts the inferred objects; Added is how
%   many. Pairs are the lane pairs of spatial:lane_pairs/1.
infer_occluded(T, Pairs, Added) :-
    neighbour_map(Pairs, Map),
    findall(O-N-Span, (has_manipulability(O, false), block_behind(Map, O, N, Span)), Blocks),
    foldl(fill_block(T), Blocks, 0, Added).

%   Span: from O's centre to the centre of the next object behind (for the back
%   wall, where an object touching it would stand beyond it).
block_behind(Map, O, N, Span) :-
    \+ at_back(O),
    neighbours(Map, O, Lane),
    \+ ( member(B, Lane), directly_behind(O, B) ),
    has_pose(O, _, Y),
    object_dims(_, D), margins(_, MY), shelf(_, SD, _, _),
    (   aggregate_all(min(YQ), (member(Q, Lane), has_pose(Q, _, YQ), YQ > Y), YNext)
    ->  Limit is YNext - D/2
    ;   Limit = SD
    ),
    Gap is Limit - (Y + D/2),
    N is round(Gap / D),
    N >= 1,
    % the gap is measured between two poses, each known within the margin
    abs(Gap - N*D) =< 2*MY,
    Span is Gap + D.

%   The inferred objects stand in O's lane at O's x (the paper's rule); under the pose filter at
%   the row's centre, where objects are put (O's x, itself seen with an error, says nothing of
%   how each hidden object stands askew in the lane), unless an object of the model is there;
%   then at O's x, unless one is there too (two lanes of one row, each with its block, inferred
%   in one pass: the second lane's object went to its own x, onto the first lane's at the centre).
fill_block(T, O-N-Span, A0, A) :-
    has_pose(O, X0, Y),
    Step is Span / (N + 1),
    findall(K, between(1, N, K), Ks),
    foldl(fill_slot(T, O, X0, Y, Step), Ks, A0, A).

fill_slot(T, O, X0, Y, Step, K, A0, A) :-
    YK is Y + K*Step,
    (   inferred_x(O, X0, YK, X)
    ->  new_object(X, YK, inference, T, _),
        A is A0 + 1
    ;   A = A0   % both places taken
    ).

inferred_x(_, X0, _, X0) :- \+ kalman, !.
inferred_x(O, X0, YK, XC) :- row_of_x(X0, R), row_centre(R, XC), \+ clashes(XC, YK, [O]), !.
inferred_x(O, X0, YK, X0) :- \+ clashes(X0, YK, [O]).
