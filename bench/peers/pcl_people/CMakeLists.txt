# PCL peers for `groundstation bench people3d`: GroundBasedPeopleDetectionApp on PCD frames,
# and PCL's HOG + SVM person classifier on given windows (`--hog-compare`).
cmake_minimum_required(VERSION 3.16)
project(pcl_people_bench C CXX)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
# Debian's VTK CMake config (pulled in by PCL) needs MPI's C component found first.
find_package(MPI COMPONENTS C)
find_package(PCL REQUIRED COMPONENTS common io people)
add_executable(pcl_people_bench main.cpp)
target_include_directories(pcl_people_bench PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(pcl_people_bench PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(pcl_people_bench ${PCL_LIBRARIES})
add_executable(pcl_person_classifier person_classifier.cpp)
target_include_directories(pcl_person_classifier PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(pcl_person_classifier PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(pcl_person_classifier ${PCL_LIBRARIES})
