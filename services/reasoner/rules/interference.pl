/*  Reconciling a stored world model with the shelf seen again (a store visit).

    Between two visits customers take products and put some back where they do not
    belong (thesis, future work: "external interference"). The model the robot stored
    when it left is loaded when it comes back (begin_visit/0 marks every belief of it
    as remembered); the first observation of the visit then decides, for each belief,
    by these rules (the customer model they assume: a customer takes the front object
    of a lane first; what stands behind an object that is still there was out of reach):

    1. dropped, unseen: the view should show it (observation.pl's rule: enough of its
       front face in line of sight) and no pose matches it: it was taken.
    2. dropped, reached_into(F): it is hidden behind F, an object that was not there at
       the last visit (put there since): a customer reached into that lane, so what is
       behind F may be gone too. Nothing says it is still there: it is not kept.
    3. dropped, conflict: it intersects an object seen now (the analysis keeps the newer
       detection).
    4. confirmed (seen where it was) or revised (seen, more than half the pose margin away
       from where the model had it: the seen pose replaces the stored one).
    5. kept, behind_remembered(F): hidden behind F, a remembered object that is still
       where it was: out of a customer's reach. kept, hidden: hidden otherwise (no object
       that is new stands in front of it), and nothing contradicts it.

    A belief is never kept silently when something contradicts it: rules 1 to 3 drop it,
    and every verdict is reported (verdicts/1), with the rule that made it.
*/
:- module(interference, [begin_visit/0, reconcile_observed/1, reconciled/1, verdicts/1]).
:- use_module(world_model).
:- use_module(spatial).

%!  begin_visit  every object of the (loaded) model is a remembered belief until the
%   first observation of the visit has been reconciled.
begin_visit :-
    retractall(remembered(_, _, _)), retractall(visit_verdict(_, _, _)),
    forall(has_pose(O, X, Y), assertz(remembered(O, X, Y))),
    % the pose filter's prior: customers have been at the shelf since, a belief's pose is known
    % no better than the margin (a seen pose then all but replaces it)
    margins(MX, MY), VX is MX**2, VY is MY**2,
    forall(( has_pose(O, _, _), retract(pose_var(O, VX0, VY0)) ),
           ( VX1 is max(VX0, VX), VY1 is max(VY0, VY), assertz(pose_var(O, VX1, VY1)) )),
    % and the prior of its existence: customers take products, so a stored belief is no more
    % likely there than not (one miss where the view shows its place then drops it, as rule 1
    % says, also with a camera that misses markers; one sighting confirms it)
    visit_prior(P0),
    forall(( has_pose(O, _, _), existence(O, P) ),
           ( P1 is min(P, P0), retractall(existence(O, _)), assertz(existence(O, P1)) )).

visit_prior(0.5).

reconciling :- remembered(_, _, _), !.

%!  reconcile_observed(+T)  after observe/2 at time T: rules 1 and 2.
reconcile_observed(T) :-
    (   reconciling
    ->  forall(( remembered(O, _, _), \+ has_pose(O, _, _) ), assertz(visit_verdict(O, dropped, unseen))),
        findall(O-F, ( remembered(O, _, _), has_pose(O, _, _), \+ has_detection(O, sight, T),
                       once(( has_detection(F, sight, T), \+ remembered(F, _, _), behind(F, O) )) ),
                Reached),
        forall(member(O-F, Reached), ( remove_object(O), assertz(visit_verdict(O, dropped, reached_into(F))) ))
    ;   true
    ).

%!  reconciled(+T)  after the analysis of the observation at time T: rules 3 to 5 for
%   the beliefs not decided yet; the visit's reconciliation is then over.
reconciled(T) :-
    (   reconciling
    ->  forall(( remembered(O, X, Y), \+ visit_verdict(O, _, _) ), settle(O, X, Y, T)),
        retractall(remembered(_, _, _))
    ;   true
    ).

settle(O, _, _, _) :- \+ has_pose(O, _, _), !, assertz(visit_verdict(O, dropped, conflict)).
settle(O, X, Y, T) :-
    has_detection(O, sight, T), !,
    has_pose(O, X1, Y1), margins(MX, MY),
    (   ( abs(X1 - X) > MX/2 ; abs(Y1 - Y) > MY/2 )
    ->  assertz(visit_verdict(O, revised, seen_elsewhere))
    ;   assertz(visit_verdict(O, confirmed, seen))
    ).
settle(O, _, _, T) :-
    (   once(( remembered(F, _, _), behind(F, O), has_detection(F, sight, T) ))
    ->  assertz(visit_verdict(O, kept, behind_remembered(F)))
    ;   assertz(visit_verdict(O, kept, hidden))
    ).

%!  verdicts(-L)  [[Object, Verdict, Reason, Other], ...] of the last reconciliation, by
%   object id; Other is the object a reason names, or ''.
verdicts(L) :-
    findall(N-[O, V, R, F], ( visit_verdict(O, V, Reason), object_number(O, N), reason_parts(Reason, R, F) ), L0),
    keysort(L0, L1), pairs_values(L1, L).

reason_parts(Reason, R, F) :-
    (   compound(Reason) -> Reason =.. [R, F] ; R = Reason, F = '' ).
