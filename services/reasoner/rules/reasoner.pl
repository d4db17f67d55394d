/*  The reasoner's entry points, called from Python through janus.
    Every update ends with the same analysis of the whole world model (paper
    Sec. III-B): remove geometric conflicts, propagate manipulability, infer
    occluded objects, repeated until nothing more is inferred.
*/
:- module(reasoner,
          [ configure_shelf/7, set_pose_filter/7, apply_push/6, apply_place/4, apply_sideways_push/5,
            apply_observation/2, analyse/1, world_state/1, state/4, rows/1, done/1,
            suggestions/1, relation/3, load_object/8, finish_load/0, model_facts/1,
            restore_facts/1
          ]).
:- use_module(world_model).
:- use_module(spatial).
:- use_module(effects).
:- use_module(observation).
:- use_module(manipulability).
:- use_module(inference).
:- use_module(shelf).
:- use_module(interference).

configure_shelf(W, D, C, G, Type, Dims, Margin) :- configure(W, D, C, G, Type, Dims, Margin).

%   Each event is applied whole or not at all: transaction/1 undoes every change to the
%   world model when the event's rules fail or raise (a bad value, a resource error).
apply_push(X, Y, Delta, Success, Travel, T) :-
    transaction(( push_effect(X, Y, Delta, Success, Travel, T), analyse(T) )).
apply_place(X, Y, Success, T) :-
    transaction(( place_effect(X, Y, Success, T), analyse(T) )).
apply_sideways_push(X, Y, DX, Success, T) :-
    transaction(( sideways_push_effect(X, Y, DX, Success, T), analyse(T) )).
apply_observation(Poses, T) :-
    transaction(( observe(Poses, T), reconcile_observed(T), analyse(T), reconciled(T) )).

%!  analyse(+T)  T is the time given to inferred objects.
analyse(T) :-
    remove_conflicts,
    analyse_loop(T, 0).

analyse_loop(T, Round) :-
    lane_pairs(Pairs),
    propagate_manipulability(Pairs),
    infer_occluded(T, Pairs, Added),
    (   Added > 0, Round < 1000
    ->  Round1 is Round + 1, analyse_loop(T, Round1)
    ;   true
    ).

%!  remove_conflicts
%   Of two intersecting objects the better-founded one stays: the one detected
%   most recently, at equal times sight before action before inference, then the
%   older identity.
remove_conflicts :-
    lane_pairs(Pairs),
    include(conflicting, Pairs, Conflicts),
    (   Conflicts == []
    ->  true
    ;   findall(O, (member(A-B, Conflicts), (O = A ; O = B)), Os0), sort(Os0, Os),
        map_list_to_pairs(precedence, Os, Keyed), keysort(Keyed, Asc), reverse(Asc, Desc),
        pairs_values(Desc, Ordered),
        keep_best(Ordered, Conflicts, [])
    ).

conflicting(A-B) :- intersect(A, B).

precedence(O, key(T, R, Neg)) :-
    latest_detection(O, M, T), method_rank(M, R),
    object_number(O, N), Neg is -N.

keep_best([], _, _).
keep_best([O|Os], Conflicts, Kept) :-
    (   member(K, Kept), ( memberchk(O-K, Conflicts) ; memberchk(K-O, Conflicts) )
    ->  remove_object(O), keep_best(Os, Conflicts, Kept)
    ;   keep_best(Os, Conflicts, [O|Kept])
    ).

%!  world_state(-Objects)
%   [[Id, X, Y, Manipulability, LatestMethod, LatestT, Asserted, Detections, SX, SY, P], ...]
%   SX, SY: the pose's standard deviations (m); P: the probability of existence.
world_state(Objects) :-
    object_list(L),
    findall([O, X, Y, M, Method, T, A, Ds, SX, SY, P],
            ( member(O-X-Y, L),
              has_manipulability(O, M),
              latest_detection(O, Method, T),
              ( asserted_manipulability(O, A) -> true ; A = unknown ),
              findall([DM, DT], has_detection(O, DM, DT), Ds),
              uncertainty(O, SX, SY, P) ),
            Objects).

uncertainty(O, SX, SY, P) :-
    ( pose_var(O, VX, VY) -> SX is sqrt(VX), SY is sqrt(VY) ; SX = 0.0, SY = 0.0 ),
    ( existence(O, P0) -> P = P0 ; P = 1.0 ).

%!  state(-Objects, -Rows, -Done, -Suggestions)
%   The conclusion the planner gets, in one call: Objects [[Id, X, Y, Manipulability,
%   LatestMethod, LatestT, SX, SY, P], ...] (world_state/1 without the detections), rows/1, done/1 and
%   suggestions/1.
state(Objects, Rows, Done, Suggestions) :-
    object_list(L),
    findall([O, X, Y, M, Method, T, SX, SY, P],
            ( member(O-X-Y, L), has_manipulability(O, M), latest_detection(O, Method, T),
              uncertainty(O, SX, SY, P) ),
            Objects),
    rows(Rows),
    done(Done),
    suggestions(Suggestions).

rows(Rows) :-
    row_states(Rs),
    findall([I, X, N, C, Occ, Blk], member(row(I, X, N, C, Occ, Blk), Rs), Rows).

done(B) :- ( shelf_done -> B = true ; B = false ).

suggestions(S) :-
    sideways_suggestions(S0),
    findall([O, X, Y, DX], member(push_sideways(O, X, Y, DX), S0), S).

%!  relation(+Name, +A, -Bs)  spatial queries: right_of, behind, in_contact.
relation(Name, A, Bs) :-
    must_be(oneof([right_of, behind, in_contact]), Name),
    (   has_pose(A, _, _) -> true
    ;   throw(error(existence_error(object, A), context(relation/3, 'no such object in the world model')))
    ),
    findall(B, (has_pose(B, _, _), call(Name, A, B)), Bs0), sort(Bs0, Bs).

%!  load_object(+Id, +X, +Y, +Asserted, +Detections, +SX, +SY, +P)  restores a snapshot object
%   (SX < 0: its uncertainty was not stored: half the margin, certain to exist).
load_object(Id, X, Y, Asserted, Detections, SX, SY, P) :-
    assertz(has_pose(Id, X, Y)),
    (   SX >= 0
    ->  VX is SX**2, VY is SY**2, set_uncertainty(Id, VX, VY, P)
    ;   margins(MX, MY), VX is (MX/2)**2, VY is (MY/2)**2, set_uncertainty(Id, VX, VY, 1.0)
    ),
    forall(member([M, T], Detections), add_detection(Id, M, T)),
    ( Asserted == unknown -> true ; set_asserted_manipulability(Id, Asserted) ),
    assertz(has_manipulability(Id, unknown)).

%   After loading: ids continue after the highest one, derived manipulability is recomputed.
finish_load :-
    findall(N, (has_pose(O,_,_), object_number(O, N)), Ns),
    max_list([0|Ns], Max), Next is Max + 1,
    retractall(world_model:next_object_id(_)), assertz(world_model:next_object_id(Next)),
    lane_pairs(Pairs), propagate_manipulability(Pairs).

%   The facts that are the world model (the shelf's configuration is not: it comes with
%   the model), for the reasoner's journal: a snapshot must restore the model exactly,
%   object numbering and failed places included.
model_predicate(has_pose/3).
model_predicate(has_detection/3).
model_predicate(asserted_manipulability/2).
model_predicate(has_manipulability/2).
model_predicate(next_object_id/1).
model_predicate(failed_place/2).
model_predicate(failed_sideways/2).
model_predicate(remembered/3).
model_predicate(visit_verdict/3).
model_predicate(pose_var/3).
model_predicate(existence/2).

%!  model_facts(-Text)  the world model's facts as Prolog text; ~q writes floats so that
%   they read back as the same float.
model_facts(Text) :-
    findall(Head, (model_predicate(N/A), functor(Head, N, A), world_model:Head), Facts),
    format(string(Text), '~q', [Facts]).

%!  restore_facts(+Text)  replaces the world model with the facts of model_facts/1, whole
%   or not at all; anything but a list of world-model facts is an error.
restore_facts(Text) :-
    term_string(Facts, Text),
    must_be(list, Facts),
    transaction(( world_model:clear_objects,
                  retractall(world_model:next_object_id(_)),
                  forall(member(F, Facts), restore_fact(F)) )).

restore_fact(F) :-
    (   callable(F), ground(F), functor(F, N, A), model_predicate(N/A)
    ->  assertz(world_model:F)
    ;   throw(error(domain_error(world_model_fact, F), context(restore_facts/1, 'not a fact of the world model')))
    ).
