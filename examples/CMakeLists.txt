# Small programs a user copies from (see examples/README.md).

# DDS planning service clients.
add_executable(dds_client dds_client.cc)
target_link_libraries(dds_client PRIVATE stamo_service)
target_link_options(dds_client PRIVATE LINKER:--as-needed)  # no libtorch at run time
stamo_warnings(dds_client)

add_executable(dds_client_c dds_client_c/plan_client.c)
target_link_libraries(dds_client_c PRIVATE stamo_idl CycloneDDS::ddsc)
