"""Calls from compiled code into a C controller's entry points, by address.

The address of an entry point is a run-time value (a field of the part's parameter record), so
the compiled loop that calls it is the same for every library and may be cached on disk. The
pointers handed to the C code point into one float64 array that the part owns: the inputs'
slots, the outputs' slots and the controller's opaque state lie in it at the slots given.
"""

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

_INT = ir.IntType(32)


def _slot_pointer(context, builder, array_type, array, slot):
    """``(void *)&array[slot]``."""
    data = context.make_array(array_type)(context, builder, array).data
    return builder.bitcast(builder.gep(data, [slot]), cgutils.voidptr_t)


@intrinsic
def call_step(typingctx, address, buffer, state_slot, inputs_slot, outputs_slot):
    """``int step(void *state, const void *inputs, void *outputs)`` at ``address``, its
    pointers into the float64 array ``buffer`` at the slots given; the C function's code."""
    if not (isinstance(address, types.Integer) and isinstance(buffer, types.Array)
            and buffer.dtype == types.float64):
        return None
    signature = types.int32(address, buffer, state_slot, inputs_slot, outputs_slot)

    def codegen(context, builder, sig, args):
        target, array, state, inputs, outputs = args
        pointer = cgutils.voidptr_t
        function = builder.inttoptr(target, ir.FunctionType(_INT, [pointer] * 3).as_pointer())
        return builder.call(function, [
            _slot_pointer(context, builder, sig.args[1], array, slot)
            for slot in (state, inputs, outputs)])
    return signature, codegen


@intrinsic
def call_reset(typingctx, address, buffer, state_slot, value):
    """``void reset(void *state, double value)`` at ``address``, the state in the float64
    array ``buffer`` at ``state_slot``."""
    if not (isinstance(address, types.Integer) and isinstance(buffer, types.Array)
            and buffer.dtype == types.float64 and isinstance(value, types.Float)):
        return None
    signature = types.void(address, buffer, state_slot, value)

    def codegen(context, builder, sig, args):
        target, array, state, speed = args
        function = builder.inttoptr(target, ir.FunctionType(
            ir.VoidType(), [cgutils.voidptr_t, ir.DoubleType()]).as_pointer())
        speed = context.cast(builder, speed, sig.args[3], types.float64)
        builder.call(function, [_slot_pointer(context, builder, sig.args[1], array, state),
                                speed])
        return context.get_dummy_value()
    return signature, codegen
