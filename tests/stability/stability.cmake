# The stability suite (label stability): one CTest per folder tests/stability/cases/<case>/{spec.json,expect},
# run by run_case.py (validate, run, measure, compare with expect). A new case is a new folder. The outcome
# table and the defects found are in docs/stability.md; the long versions are bench/stability_long.sh.
file(GLOB msc_stability_cases LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_LIST_DIR}/cases/*)
foreach(dir IN LISTS msc_stability_cases)
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/expect)
    get_filename_component(case ${dir} NAME)
    msc_script_test(NAME stability_${case} LABELS stability
                    COMMAND ${MSC_PYTHON} ${CMAKE_CURRENT_LIST_DIR}/run_case.py ${dir} TIMEOUT 300)
  endif()
endforeach()
# Owed item 13: the equilibrium residual is normalised per 200 steps, so record.every_steps does not decide
# when a stage ends (docs/protocol.md).
msc_script_test(NAME stability_residual_window LABELS stability
                COMMAND ${MSC_PYTHON} ${CMAKE_CURRENT_LIST_DIR}/residual_window.py TIMEOUT 300)
