//! The five services of the loop, each a thin iceoryx2 shell over one step
