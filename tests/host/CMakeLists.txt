# host/: the analysis tools and their library (needs ENDLESS_BUILD_HOST), the monitor (needs LCM)
add_subdirectory(analysis) # robot files, feasibility, workspace, interference, pack, plot, reproduce, bad input
if(TARGET endless_monitor)
  add_subdirectory(monitor) # endless monitor / plot: needs LCM (ENDLESS_WITH_LCM)
endif()
