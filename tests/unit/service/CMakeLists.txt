stamo_test(service_codec_test SOURCES codec_test.cc
  LIBS stamo_service LABELS unit service TIMEOUT 60)
target_include_directories(service_codec_test PRIVATE ${PROJECT_SOURCE_DIR}/src/service)
stamo_test(service_test_backend_test SOURCES test_backend_test.cc
  LIBS stamo_service LABELS unit service TIMEOUT 60)
stamo_test(service_plan_server_test SOURCES plan_server_test.cc SERIAL
  LIBS stamo_service LABELS unit service TIMEOUT 120)
target_include_directories(service_plan_server_test PRIVATE ${PROJECT_SOURCE_DIR}/src/service)
stamo_test(service_image_header_test SOURCES image_header_test.cc
  LIBS stamo_service opencv_imgcodecs LABELS unit service TIMEOUT 60)
stamo_test(service_request_limits_test SOURCES request_limits_test.cc
  LIBS stamo_service opencv_imgcodecs LABELS unit service TIMEOUT 60)
target_include_directories(service_request_limits_test PRIVATE ${PROJECT_SOURCE_DIR}/src/service)
stamo_test(service_security_unit_test SOURCES security_test.cc
  LIBS stamo_service LABELS unit service security TIMEOUT 120)
