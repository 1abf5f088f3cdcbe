// Boost.Asio for the project: Boost 1.74's asio/awaitable.hpp uses
// std::exchange without including <utility>, which breaks under C++20.
#pragma once

#include <utility>

#include <boost/asio.hpp>
