# Test layers: unit and physics (label "physics"), slow validations (label "long",
# run on request: ctest -L long), service and end-to-end (label "e2e").
add_subdirectory(engine)
add_subdirectory(scenes)
add_subdirectory(plot)
add_subdirectory(studies)
add_subdirectory(storage)
add_subdirectory(api)
add_subdirectory(service)
add_subdirectory(e2e)
add_subdirectory(accuracy)
add_subdirectory(golden)
add_subdirectory(web)
add_subdirectory(slurm)
