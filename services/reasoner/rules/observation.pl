/*  Observations (paper Sec. III-B, third feature): poses without identities.
    1. associate each pose with the nearest known object within the pose error
       margin (one to one): that confirms the object, at the seen pose;
    2. a pose that matches nothing is a newly seen object ('sight');
    3. a known object that the view should show (enough of its front face in
       line of sight) but that no pose matched is rejected: its pose, from an
       action, an inference or an old sighting, is not right.
    Conflicts (intersections) are resolved afterwards, with every other update.
*/
:- module(observation, [observe/2]).
:- use_module(world_model).
:- use_module(spatial).

%!  observe(+Poses, +T)  Poses: [[X, Y], ...], [[X, Y, S], ...] or [[X, Y, SX, SY], ...] in the
%   shelf frame, S the seen pose's standard deviation per axis, SX across the shelf and SY into it
%   (m; the Kalman filter's measurement noise: a marker's range is less certain than its place
%   across the image).
observe(Poses, T) :- kalman, !, observe_filtered(Poses, T).
observe(Poses0, T) :-
    maplist(xy, Poses0, Poses),
    margins(MX, MY),
    numbered(Poses, 0, Numbered),
    findall(Dist-(I-O),
            ( member(I-[X, Y], Numbered),
              has_pose(O, XO, YO),
              abs(XO - X) =< MX, abs(YO - Y) =< MY,
              Dist is (XO - X)**2 + (YO - Y)**2 ),
            Candidates0),
    keysort(Candidates0, Candidates),
    assign(Candidates, [], [], Matches),
    forall(member(I-O, Matches),
           ( nth0(I, Poses, [X, Y]), set_pose(O, X, Y), add_detection(O, sight, T) )),
    pairs_keys(Matches, MatchedPoses),
    forall(( member(I-[X, Y], Numbered), \+ memberchk(I, MatchedPoses) ),
           new_object(X, Y, sight, T, _)),
    findall(O, has_detection(O, sight, T), Seen),
    reject_unseen(Seen).

numbered([], _, []).
numbered([P|Ps], I, [I-P|Ns]) :- I1 is I + 1, numbered(Ps, I1, Ns).

%   Greedy one-to-one assignment, nearest pairs first.
assign([], _, _, []).
assign([_-(I-O)|Cs], UsedI, UsedO, Ms) :-
    (   ( memberchk(I, UsedI) ; memberchk(O, UsedO) )
    ->  assign(Cs, UsedI, UsedO, Ms)
    ;   Ms = [I-O|Ms1], assign(Cs, [I|UsedI], [O|UsedO], Ms1)
    ).

%   An object should have been seen when at least half of its front face is in
%   line of sight (thesis Sec. 4.3.2), plus the margin so that a pose error does
%   not reject an object that is in fact half hidden. Removing one may expose
%   another, hence the loop.
reject_unseen(Seen) :-
    pose_margin(F), Threshold is min(1.0, 0.5 + F),
    object_dims(W, _), pairs_within(W, Pairs), neighbour_map(Pairs, Map),
    (   has_pose(O, _, _), \+ memberchk(O, Seen),
        neighbours(Map, O, Candidates),
        visible_fraction(O, Candidates, V), V >= Threshold
    ->  remove_object(O),
        reject_unseen(Seen)
    ;   true
    ).

xy([X, Y|_], [X, Y]).

/*  The Kalman filter (thesis Sec. 5.2, future work: "a Bayesian filter with the stored pose as
    the prior"). Each object's pose is a Gaussian: the mean (has_pose/3) and a variance per
    axis (pose_var/3). A seen pose is a measurement with its own variance S^2:
    1. association by Mahalanobis distance (D^2 = dx^2/(vx + SX^2) + dy^2/(vy + SY^2)), one to
       one, nearest first, never further than half an object away (one product's place cannot
       be another's); at a store visit's first observation only within the pose error margin
       (a product a customer put back off its place is another object: interference.pl);
    2. a matched object's pose is updated (gain K = v/(v + S^2) per axis; beyond the 99% gate
       of two degrees of freedom, 9.21, robustly: robust_update/5) and its probability of
       existence raised (Bayes: the detector sees a present marker with 1 - MissRate, a false
       one with SpuriousRate);
    3. a pose that matches nothing is a new object, its variance SX^2 and SY^2, its probability of
       existence 1 - SpuriousRate (at least 0.5);
    4. an object the view should show that no pose matched has its probability lowered, and
       goes when it falls below the threshold (with MissRate 0, a camera that misses nothing:
       at once, as the paper's rule).
*/
observe_filtered(Poses, T) :-
    pose_filter(_, Sight, _, _, _, _, _),
    object_dims(W, D), HW is W/2, HD is D/2, margins(MX, MY),
    ( remembered(_, _, _) -> Reconciling = true ; Reconciling = false ),
    numbered(Poses, 0, Numbered),
    findall(M2-(I-O),
            ( member(I-[X, Y|Rest], Numbered), noise(Rest, Sight, SX, SY),
              has_pose(O, XO, YO), DX is X - XO, DY is Y - YO,
              abs(DX) =< HW, abs(DY) =< HD,
              ( pose_var(O, VX, VY) -> true ; VX is (MX/2)**2, VY is (MY/2)**2 ),
              M2 is DX**2/(VX + SX**2) + DY**2/(VY + SY**2),
              (   abs(DX) =< MX, abs(DY) =< MY
              ->  true
              ;   Reconciling == false
              ) ),
            Candidates0),
    keysort(Candidates0, Candidates),
    assign(Candidates, [], [], Matches),
    forall(member(I-O, Matches),
           ( nth0(I, Poses, [X, Y|Rest]), noise(Rest, Sight, SX, SY), robust_update(O, X, Y, SX, SY),
             seen_again(O), add_detection(O, sight, T) )),
    pairs_keys(Matches, MatchedPoses),
    pose_filter(_, _, _, _, _, _, Spurious), P0 is max(0.5, 1 - Spurious),
    forall(( member(I-[X, Y|Rest], Numbered), \+ memberchk(I, MatchedPoses) ),
           ( noise(Rest, Sight, SX, SY), within_walls(X, Y, XW, YW), new_object(XW, YW, sight, T, O),
             VX is SX**2, VY is SY**2, set_uncertainty(O, VX, VY, P0) )),
    findall(O, has_detection(O, sight, T), Seen),
    doubt_unseen(Seen).

noise([SX, SY|_], _, SX, SY) :- !.
noise([S], _, S, S) :- !.
noise([], Sight, Sight, Sight).

%   Beyond the 99% gate (9.21) a seen pose is an outlier of the camera, or the belief is wrong:
%   the update is Huber's (the measurement's variance scaled by D^2/9.21, so that it pulls as a
%   pose on the gate would), and the variance is kept at least a third of the residual squared,
%   so that the next sightings move the belief quickly if it was the belief that was wrong. (A
%   new object and the conflict rule instead replaced a well-known belief by one outlier: the
%   last image before the object was hidden then left it 20 mm off.)
robust_update(O, X, Y, SX, SY) :-
    has_pose(O, XO, YO), pose_var(O, VX, VY),
    DX is X - XO, DY is Y - YO, M2 is DX**2/(VX + SX**2) + DY**2/(VY + SY**2),
    (   M2 =< 9.21
    ->  kalman_update(O, X, Y, SX, SY)
    ;   SX1 is SX*sqrt(M2/9.21), SY1 is SY*sqrt(M2/9.21),
        kalman_update(O, X, Y, SX1, SY1),
        pose_var(O, VX1, VY1),
        VX2 is max(VX1, (DX/3)**2), VY2 is max(VY1, (DY/3)**2),
        retractall(pose_var(O,_,_)), assertz(pose_var(O, VX2, VY2))
    ).

%   The updated mean is kept where an object's centre can be (half an object from the side walls
%   and the back; the front is open, a product may stand out of it): a marker at the back seen
%   from ~1 m came out beyond the back wall by more than the margin, and the model kept an
%   object where none can stand.
kalman_update(O, X, Y, SX, SY) :-
    has_pose(O, XO, YO), pose_var(O, VX, VY),
    KX is VX/(VX + SX**2), KY is VY/(VY + SY**2),
    X0 is XO + KX*(X - XO), Y0 is YO + KY*(Y - YO),
    VX1 is (1 - KX)*VX, VY1 is (1 - KY)*VY,
    within_walls(X0, Y0, X1, Y1),
    set_pose(O, X1, Y1),
    retractall(pose_var(O,_,_)), assertz(pose_var(O, VX1, VY1)).

within_walls(X, Y, XW, YW) :-
    shelf(SW, SD, _, _), object_dims(W, D),
    XL is W/2, XH is SW - W/2, YL is -SD, YH is SD - D/2,
    inside(X, XL, XH, XW), inside(Y, YL, YH, YW).

inside(V, Lo, Hi, V1) :-       % a pose on the limit, to rounding, stays as it is
    (   V < Lo - 1.0e-9 -> V1 = Lo
    ;   V > Hi + 1.0e-9 -> V1 = Hi
    ;   V1 = V
    ).

%   Bayes on the probability of existence: seen with probability PD = 1 - MissRate when it is
%   there, a false marker with PF = SpuriousRate (at least 1%: a belief is never certain).
seen_again(O) :-
    detector(PD, PF), existence(O, P),
    P1 is min(0.999, PD*P / (PD*P + PF*(1 - P))),
    retractall(existence(O,_)), assertz(existence(O, P1)).

detector(PD, PF) :- pose_filter(_, _, _, _, _, Miss, Spurious), PD is 1 - Miss, PF is max(0.01, Spurious).

%   As reject_unseen/1, but an object that should have been seen loses probability (once per
%   observation) instead of going at once: it goes when it falls below the threshold.
doubt_unseen(Seen) :- doubt_unseen(Seen, []).

doubt_unseen(Seen, Doubted) :-
    pose_margin(F), Threshold is min(1.0, 0.5 + F),
    object_dims(W, _), pairs_within(W, Pairs), neighbour_map(Pairs, Map),
    (   has_pose(O, _, _), \+ memberchk(O, Seen), \+ memberchk(O, Doubted),
        neighbours(Map, O, Candidates),
        visible_fraction(O, Candidates, V), V >= Threshold
    ->  lower_existence(O),
        doubt_unseen(Seen, [O|Doubted])
    ;   true
    ).

lower_existence(O) :-
    pose_filter(_, _, _, _, Threshold, Miss, _), detector(PD, PF),
    ( existence(O, P) -> true ; P = 1.0 ),
    (   Miss =:= 0
    ->  remove_object(O)               % a camera that misses nothing: it is not there
    ;   P1 is (1 - PD)*P / ((1 - PD)*P + (1 - PF)*(1 - P)),
        (   P1 < Threshold
        ->  remove_object(O)
        ;   retractall(existence(O,_)), assertz(existence(O, P1))
        )
    ).
