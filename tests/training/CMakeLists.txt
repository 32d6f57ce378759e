# Tests for lapknot::training.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  # The tests that share a session (a function-local static) run in one process, so it runs once:
  # test_ties.cpp's expert_single() and expert_square(), test_session.cpp's expert_handoff() and
  # novice_handoff() (about 80 s of the sanitizer run saved). The expert's single throw (135 s
  # under the sanitizers, 3.5 s in Release) is long-physics: its grasp, wrap and crossing tracker
  # run there in TyingPolicy.* (a second of the same scene) and
  # Session.TheCrossingTrackerIsCheckedAgainstTheClassifierAtEveryFrame, the jaw contact in
  # Environment.*, the security pull in KnotSecurity.*.
  # SLOW: whole ties of 10-45 s each in Release (about 245 s in all), which `ctest -LE slow` leaves out.
  set(tie InstrumentTie)
  lapknot_test(test_training SOURCES ${sources} LIBS lapknot::training nlohmann_json::nlohmann_json
               TOGETHER ${tie}.TheExpertsSingleThrowAndTheNovicesAgainstIt
                        "${tie}.SingleThrowIsAnOverhandTiedRoundTheLeftJaws:${tie}.TrainingStoresTheScriptedSingleThrowAsAnOverhandAttempt:${tie}.NoviceSingleThrowIsSlowerWithMoreMotionAndForce"
                        ${tie}.TheExpertsSquareKnotAndTheNovicesAgainstIt
                        "${tie}.SquareKnotIsTwoThrowsOfOppositeSenseStoredAsAPassingAttempt:${tie}.NoviceSquareKnotIsSlowerWithMoreMotionAndForce"
                        NeedleHandoff.TheExpertsAndTheNovicesHandOffsAndTheirGoals
                        "NeedleHandoff.TheExpertHandsTheNeedleLeftAndBackAndPasses:NeedleHandoff.TheNoviceIsSlowerAndTravelsFurtherThanTheExpert:ErrorCounts.TheExpertsHandOffHasNoErrorsAndTheNovicesEarlyCloseIsItsOneMissedGrasp:Goal.TheHandOffEndsOnceHandedBackAndReplaysBitForBitSayingGoalMet:Goal.WithoutAGoalAScriptedSessionRunsAsItsScriptDoes"
               SLOW ${tie}.TheExpertsSquareKnotAndTheNovicesAgainstIt
                    ${tie}.FlsKnotIsADoubleThrowThenTwoSinglesEachOfTheOtherSenseStoredAsAPassingAttempt
                    ${tie}.SurgeonsKnotIsADoubleThrowThenASingleOfTheOtherSenseStoredAsAPassingAttempt
                    ${tie}.GrannyKnotIsTwoThrowsOfTheSameSenseAndFailsTheSquareKnot
                    ${tie}.ATangledDoubleThrowIsStoredAsTheFailedAttemptItIs
                    ${tie}.ATailDroppedInTheSecondThrowIsStoredAsTheFailedAttemptItIs
                    ${tie}.SelfFrictionHoldsTheLaidDownFirstThrowOnceTheTailIsLetGo
                    Cohort.TwoTraineesTrainIntoTheDatabaseAndTheExpertScoresHigher
                    SquareThrowCue.TheSecondThrowOfASquareTieIsTappedAsTheTrackerLaysItDownAndTheReplayTapsAlike
                    SquareThrowCue.AGrannysSecondThrowIsLaidDownUntapped
               LONG_PHYSICS ${tie}.TheExpertsSingleThrowAndTheNovicesAgainstIt)
endif()
# Its files share file-local names (kRoot, fls(), temp_dir(), kSanitizerBuild): no unity build.
if(TARGET test_training)
  set_target_properties(test_training PROPERTIES UNITY_BUILD OFF)
endif()
