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

%!  observe(+Poses, +T)  Poses: [[X, Y], ...] in the shelf frame.
observe(Poses, T) :-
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
