<testsuite>
	<testcase name="multihost_integration_test" classname="x" time="1" status="notrun">
		<system-out>[  SKIPPED ] MultiHost.DiscoveryGoesOnlyThroughTheServers (0 ms)
</system-out></testcase>
	<testcase name="report_test" classname="report_test" time="1" status="run">
		<system-out>[  SKIPPED ] Report.PicturesAreDrawn (0 ms)
[  SKIPPED ] 1 test, listed below:
[  SKIPPED ] Report.PicturesAreDrawn
</system-out></testcase>
	<testcase name="other_test" classname="x" time="1" status="notrun"></testcase>
</testsuite>
