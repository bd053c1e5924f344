# `airhockey security documents|table`: the lab's DDS Security governance and permissions from the
# access table (dds/access.hpp); deploy/security/make-pki.sh makes the certificates and signs them.
add_executable(airhockey-security src/security_main.cpp)
target_link_libraries(airhockey-security PRIVATE airhockey::dds airhockey_warnings)
