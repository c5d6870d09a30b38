# gannet::web — the vehicle HTTP/WebSocket API server (Boost.Beast), the shore station's
# mirror and link clients. web/ui (the browser UI) is built separately and only served from here.
find_package(Boost 1.81 REQUIRED CONFIG COMPONENTS headers)
find_package(Threads REQUIRED)
# The MQTT client of the broker links (Debian: libmosquitto-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(MOSQUITTO REQUIRED IMPORTED_TARGET libmosquitto)
# HTTPS/WSS for the API and the shore's links (Debian: libssl-dev).
find_package(OpenSSL REQUIRED)
gannet_add_library(web
  SOURCES
    src/beast_impl.cpp
    src/http.cpp
    src/json_body.cpp
    src/auth.cpp
    src/static_files.cpp
    src/router.cpp
    src/server.cpp
    src/live_hub.cpp
    src/json_views.cpp
    src/vehicle_api.cpp
    src/http_client.cpp
    src/shore.cpp
    src/track_export.cpp
    src/mqtt_client.cpp
    src/vehicle_broker.cpp
    src/shore_broker.cpp
  PUBLIC_DEPS gannet::runtime gannet::storage Boost::headers Threads::Threads nlohmann_json::nlohmann_json
  PRIVATE_DEPS gannet::engine gannet::missions PkgConfig::MOSQUITTO OpenSSL::SSL OpenSSL::Crypto
)
# Asio and Beast are compiled once (src/beast_impl.cpp) instead of in every file that uses them.
target_compile_definitions(gannet_web PUBLIC BOOST_ASIO_SEPARATE_COMPILATION BOOST_BEAST_SEPARATE_COMPILATION
  BOOST_ASIO_NO_DEPRECATED)
target_compile_definitions(gannet_web PRIVATE GANNET_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
