# The report of a fine-tuning campaign: reads the coordinator's episodes.csv and evaluations.csv
# of a run folder and writes RUN/report/ (learning curve, success by start region, constraint
# figures, report.md). The pictures need the gnuplot binary at run time, nothing at build time.
airhockey_add_library(campaign_report SOURCES src/report.cpp PRIVATE_LIBS airhockey::runtime)

if(AIRHOCKEY_BUILD_TESTS)
  airhockey_add_test(campaign_report_test SOURCES test/report_test.cpp
    LIBS airhockey::campaign_report LABELS unit TIMEOUT 120)
endif()
