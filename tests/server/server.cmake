# meniscusd tests (label "server"): a real daemon on a free loopback port, real HTTP through curl.
# The scripts need $MSC_BUILD_DIR/meniscusd (build the meniscusd target first).
msc_test(NAME server_sha256 LABELS server unit SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/server/test_sha256.c
         ${CMAKE_SOURCE_DIR}/server/sha256.c TIMEOUT 60)
msc_script_test(NAME server_openapi_routes LABELS server TIMEOUT 60
                COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/server/openapi_routes.sh)
msc_script_test(NAME server_http LABELS server TIMEOUT 120
                COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/server/http_basics.sh)
msc_script_test(NAME server_jobs LABELS server TIMEOUT 400
                COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/server/jobs_lifecycle.sh)
msc_script_test(NAME server_auth LABELS server TIMEOUT 180
                COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/server/auth_quotas.sh)
msc_script_test(NAME server_restart LABELS server TIMEOUT 300
                COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/server/restart_recovery.sh)
msc_script_test(NAME server_config LABELS server TIMEOUT 60
                COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/server/config_cli.sh)
msc_script_test(NAME server_queue LABELS server TIMEOUT 180
                COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/server/queue_fairness.sh)
msc_script_test(NAME server_divergence_guard LABELS "server;stability" TIMEOUT 120
                COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/server/divergence_guard.sh)
msc_script_test(NAME server_device_auto LABELS server TIMEOUT 120
                COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/server/device_auto.sh)
