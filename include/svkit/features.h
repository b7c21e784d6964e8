#pragma once
/// \file features.h
/// The former name of fpfh.h, kept so that existing `#include <svkit/features.h>`
/// lines still compile; include svkit/fpfh.h in new code.
#include "svkit/fpfh.h"
