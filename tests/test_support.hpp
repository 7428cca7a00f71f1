#pragma once
// The one include of the test framework (Catch2 v2 on Debian 12): a move to v3 touches only this file.
#include <catch2/catch.hpp>
