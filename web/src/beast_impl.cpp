// The one translation unit that compiles Asio and Beast (separate compilation: see
// web/CMakeLists.txt), so the rest of web/ and its tests build faster.
#include <boost/asio/impl/src.hpp>
#include <boost/asio/ssl/impl/src.hpp>
#include <boost/beast/src.hpp>
