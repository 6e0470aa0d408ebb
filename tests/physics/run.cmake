# The offline runner end to end: results file, checkpoint/resume bit-identical, kill -9 durability.
msc_script_test(NAME run_cli LABELS physics COMMAND bash ${CMAKE_CURRENT_LIST_DIR}/run_cli.sh TIMEOUT 600)
# Checkpoint-and-stop after every record, then resume: the two parts equal the uninterrupted run bit for bit,
# stops at the ends of stages included (tests/physics/run_resume_windows.c)
msc_test(NAME run_resume_windows LABELS physics SOURCES ${CMAKE_CURRENT_LIST_DIR}/run_resume_windows.c
         ARGS ${CMAKE_CURRENT_LIST_DIR}/specs/resume-stages.json TIMEOUT 300)
# the same with a free grain driving the fluid (DEM state, moving solid map, booking; docs/stability.md Owed 20)
msc_test(NAME run_resume_windows_moving LABELS physics SOURCES ${CMAKE_CURRENT_LIST_DIR}/run_resume_windows.c
         ARGS ${CMAKE_CURRENT_LIST_DIR}/specs/resume-moving.json TIMEOUT 300)
