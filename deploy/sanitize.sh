#!/usr/bin/env bash
# The sanitizer build: AddressSanitizer + UndefinedBehaviorSanitizer (default) of the unit tests and
# the DDS exchange test, built into build-asan/ and run there. Any report fails the run
# (-fno-sanitize-recover=all, halt_on_error). Fast DDS, LibTorch, MuJoCo and OpenCV are Debian's
# uninstrumented libraries: what is checked is the project's own code and its calls into them.
# Usage: deploy/sanitize.sh            (ASan + UBSan)
#        SANITIZE=thread deploy/sanitize.sh   (ThreadSanitizer, into build-tsan/)
# Environment: JOBS (default: cores), BUILD_DIR (default build-asan or build-tsan), EXCLUDE (a regex
# of unit tests to leave out, e.g. the LibTorch ones on a slow machine:
# EXCLUDE='^(sac_test|sac_learning_test|shipped_policy_test|learner_test)$').
set -euo pipefail
cd "$(dirname "$0")/.."
sanitize="${SANITIZE:-address,undefined}"
case "$sanitize" in
  thread) default_dir=build-tsan ;;
  *) default_dir=build-asan ;;
esac
build_dir="${BUILD_DIR:-$default_dir}"
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DAIRHOCKEY_WERROR=ON \
  -DAIRHOCKEY_BUILD_BENCH=OFF "-DAIRHOCKEY_SANITIZE=$sanitize"
# The unit tests, the DDS exchange test and the peer program it starts.
mapfile -t unit_tests < <(cd "$build_dir" && ctest -N -L unit | sed -n 's/^ *Test *#[0-9]*: //p' |
  { if [[ -n "${EXCLUDE:-}" ]]; then grep -Ev "$EXCLUDE"; else cat; fi; })
cmake --build "$build_dir" -j "${JOBS:-$(nproc)}" --target "${unit_tests[@]}" dds_exchange_test airhockey-dds-peer
# new_delete_type_mismatch=0: Fast DDS 2.9 (Debian's, not ours) deletes its statistics writer
# (StatisticsWriterImpl, allocated with its own size) through RTPSWriter's sized delete at every
# DataWriter's deletion; ASan reports that in every DDS test before it reaches our code (2026-12-22).
export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1:new_delete_type_mismatch=0"
# The closed loop's 2000 episodes per loop take more than its 600 s under the instrumentation: the
# sanitizer run checks 200 (the test prints a NOTE saying so); the 2000 are the normal suite's.
export AIRHOCKEY_CLOSED_LOOP_EPISODES="${AIRHOCKEY_CLOSED_LOOP_EPISODES:-200}"
export LSAN_OPTIONS="suppressions=$PWD/deploy/sanitize/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$PWD/deploy/sanitize/tsan.supp"
cd "$build_dir"
ctest -R "^($(IFS='|'; echo "${unit_tests[*]}")|dds_exchange_test)\$" -j "${JOBS:-$(nproc)}" --output-on-failure --timeout 1800
