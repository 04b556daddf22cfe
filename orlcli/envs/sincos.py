"""The double-pole simulator's sine and cosine: glibc 2.36's ``__sincos_fma``, transcribed.

The double-pole simulator is chaotic near the optimum, so the last bit of every
sine and cosine is part of its definition. This module is that definition: for
|x| < 105414336, sin and cos are glibc 2.36's ``__sincos_fma``, the x86-64 build that
glibc selects on CPUs with FMA and AVX2 (what Shark's C++ simulator computes on such
a Linux machine), transcribed operation for operation. Below that bound glibc takes
one of three paths, and so does the transcription:

- |x| < 0.855: ``do_sin(x, 0)`` and ``do_cos(x, 0)``, a Taylor polynomial below
  0.126 and otherwise the table of sin and cos at multiples of 1/128 with
  polynomials in the remainder;
- 0.855 <= |x| < 2.426: the same functions of pi/2 - |x|, formed to 106 bits as
  a + da: sin x = copysign(do_cos(a, da), x) and cos x = do_sin(a, da);
- 2.426 <= |x| < 105414336: ``reduce_sincos``, x - n pi/2 to 136 bits as b + db
  (pi/2 in four parts, n the integer nearest to x 2/pi), then do_sin and do_cos of
  it: for n = 1 or 2 of b + db negated, for an odd n exchanged, and the cosine
  negated for n = 2 or 3, as ``s_sincos.c`` does.

glibc is where the arithmetic comes from, not what runs: every double-pole kernel
computes this transcription, whatever C library and CPU the process has. Each ``fma``
step is LLVM's ``llvm.fma.f64``, rounded once on every platform (an FMA instruction,
or else the C library's correctly rounded ``fma``), and the rest is plain IEEE
arithmetic and a table, so these values are the same on every OS and CPU.

Beyond the bound (where glibc switches to its multi-precision ``__branred``), and for
inf and NaN, libm's ``sin`` and ``cos`` serve. No finite angle of the simulator gets
there: a state's angles are within 36 degrees (0.63 rad), and the largest
intermediate RK4 stage angle in 340,000 random policies (near theta*, in random
search's box and wide) was 56 rad, in a failing step. Only a state that has
overflowed (NaN, already failed) meets libm.

``sincos(x)`` is the first path without branches: both of do_sin's branches are
computed and one is selected, so that LLVM vectorises a loop over many episodes (4
lanes with AVX2, gathering the table). It also says whether x lies in its range
(``exact``), and a caller must take ``sin_cos``'s values where it does not.
``sin_cos(x)`` is the simulator's sine and cosine of any x: ``sincos`` in its range,
else ``wide_sin_cos``, the other two paths (scalar, with glibc's branches) and libm
beyond them.

Source: glibc 2.36, ``sysdeps/ieee754/dbl-64/s_sincos.c`` and ``s_sin.c``
(``do_sin``, ``do_cos``, ``TAYLOR_SIN``, ``reduce_sincos``), the coefficients of
``usncs.h`` and the table ``sincostab.c``. The constants, and which products the
compiler fused into an addition (in ``reduce_sincos``, all of them), are those of the
built ``__sincos_fma``, read from its machine code. On a machine with that very glibc
and FMA, ``tests/envs/test_sincos.py`` compares the transcription with ``math.sin``
and ``math.cos`` bit for bit on tens of millions of arguments.

>>> sincos(0.3)[2], sincos(1.0)[2]  # the second is outside the branch-free range
(True, False)
>>> sin_cos(0.5) == sincos(0.5)[:2], sin_cos(2.0) == wide_sin_cos(2.0)
(True, True)
"""

from __future__ import annotations

import functools
import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def fma(typingctx, a, b, c):
    """a * b + c rounded once, on every platform (LLVM's ``llvm.fma.f64``; vectorisable).

    Without an FMA instruction LLVM calls the C library's ``fma``, which rounds correctly.
    """
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        fn = cgutils.get_or_insert_function(
            builder.module,
            ir.FunctionType(ir.DoubleType(), [ir.DoubleType()] * 3),
            "llvm.fma.f64",
        )
        return builder.call(fn, args)

    return sig, codegen


def _double(bits: int) -> float:
    return float(np.array(bits, dtype=np.uint64).view(np.float64))


_BIG = _double(0x42C8000000000000)  # 1.5 * 2**45: big + |x| rounds |x| to a multiple of 1/128
_TAYLOR_LIMIT = _double(0x3FC020C49BA5E354)  # 0.126: below it, sin is a polynomial
_TINY_LIMIT = _double(0x3E40000000000000)  # 2**-27: below it, sin x = x and cos x = 1
# glibc compares the high word of |x|, so each limit is a double with a zero low word
_TABLE_LIMIT = _double(0x3FEB600000000000)  # 0.85546875: below it, x itself is looked up
_HALF_PI_LIMIT = _double(0x400368FD00000000)  # 2.4262638: |pi/2 - |x|| stays in the table
_REDUCE_LIMIT = _double(0x419921FB00000000)  # 105414336: the end of the transcribed range
_LAST_ROW = 109.0 / 128.0  # the table's last argument
_SN3 = _double(0xBFC5555555555515)
_SN5 = _double(0x3F811110E829872F)
_CS2 = _double(0x3FE0000000000000)
_CS4 = _double(0xBFA5555555555535)
_CS6 = _double(0x3F56C16BEDD9E239)
_S1 = _double(0xBFC5555555555555)
_S2 = _double(0x3F81111111110ECE)
_S3 = _double(0xBF2A01A019DB08B8)
_S4 = _double(0x3EC71DE27B9A7ED9)
_S5 = _double(0xBE5ADDFFC2FCDF59)
# pi/2 as hp0 + hp1 (106 bits), for pi/2 - |x|
_HP0 = _double(0x3FF921FB54442D18)
_HP1 = _double(0x3C91A62633145C07)
# reduce_sincos: 2/pi, and pi/2 in four parts; mp1, mp2 and pp3 have at most 27
# significant bits, so that their products with n < 2**26 are exact
_HPINV = _double(0x3FE45F306DC9C883)
_TOINT = _double(0x4338000000000000)  # 1.5 * 2**52: toint + y rounds y to an integer
_MP1 = _double(0x3FF921FB58000000)
_MP2 = _double(0xBE4DDE973C000000)
_PP3 = _double(0xBC8CB3B398000000)
_PP4 = _double(0xBACD747F23E32ED7)

#: sin(i/128) and cos(i/128) for i = 0..109, each as a double and its correction:
#: (sn, ssn, cs, ccs) per row, as glibc's ``__sincostab`` stores them.
_TABLE = np.array(
    [
        0x0000000000000000,
        0x0000000000000000,
        0x3FF0000000000000,
        0x0000000000000000,
        0x3F7FFFEAAAAEEEEF,
        0xBC1E45E2EC67B77C,
        0x3FEFFFC000155552,
        0x3C8F4A01A0196DAE,
        0x3F8FFFAAAAEEEED5,
        0xBC02AB639A9F0777,
        0x3FEFFF000155549F,
        0x3C828A28A03A5EF3,
        0x3F97FF7001033255,
        0x3BFEFE2B51527336,
        0x3FEFFDC006BFF7E6,
        0x3C8AE6DAE86977BD,
        0x3F9FFEAAAEEEE86F,
        0xBC3CD406FB224AE2,
        0x3FEFFC00155527D3,
        0xBC83B54492D89B5B,
        0x3FA3FEB2B12D45D5,
        0x3C34EC54203D1C11,
        0x3FEFF9C03414A7BA,
        0x3C6991F4BE6C59BF,
        0x3FA7FDC01032FBA9,
        0xBC4599BDF46E997A,
        0x3FEFF7006BFDF99F,
        0xBC78B3B560648D5F,
        0x3FABFC6D78586DAC,
        0x3C18E4FD03DBF236,
        0x3FEFF3C0C8103A31,
        0x3C74856DBDDC0E66,
        0x3FAFFAAAEEED4EDB,
        0xBC42D16D32684B69,
        0x3FEFF0015549F4D3,
        0x3C8328387B99426F,
        0x3FB1FC343D808BEF,
        0xBC5F3D32E6F3BE4F,
        0x3FEFEBC222A8EF9F,
        0x3C57934934F54C77,
        0x3FB3FACB12D1755B,
        0xBC5921915299468C,
        0x3FEFE7034129EF6F,
        0xBC6CBF4337C96F97,
        0x3FB5F911FD10B737,
        0xBC50184F02BE9102,
        0x3FEFE1C4C3C873EB,
        0xBC35A9C9057C4A02,
        0x3FB7F701032550E4,
        0x3C3AFC2D1800501A,
        0x3FEFDC06BF7E6B9B,
        0x3C831902B535F8DB,
        0x3FB9F4902D55D1F9,
        0x3C52696D7EAC1DC1,
        0x3FEFD5C94B43E000,
        0xBC62E768CB4F92F9,
        0x3FBBF1B78568391D,
        0x3C5E91841DEA4CC8,
        0x3FEFCF0C800E99B1,
        0x3C6EA3D786D186AC,
        0x3FBDEE6F16C1CCE6,
        0xBC450F8E2FB71673,
        0x3FEFC7D078D1BC88,
        0x3C8075D2447DB685,
        0x3FBFEAAEEE86EE36,
        0xBC4AFCB2BCC6F03B,
        0x3FEFC015527D5BD3,
        0x3C8B68F35094EFB8,
        0x3FC0F3378DDD71D1,
        0x3C6D8468724F0F9E,
        0x3FEFB7DB2BFE0695,
        0x3C821DADF4F65AB1,
        0x3FC1F0D3D7AFCEAF,
        0xBC66EF95099769A5,
        0x3FEFAF22263C4BD3,
        0xBC552ACE133A2769,
        0x3FC2EE285E4AB88F,
        0xBC6E4D0F05DEE058,
        0x3FEFA5EA641C36F2,
        0x3C404DA6ED17CC7C,
        0x3FC3EB312C5D66CB,
        0x3C647D666B66CB91,
        0x3FEF9C340A7CC428,
        0x3C8C5B6B063B7462,
        0x3FC4E7EA4DC5F27B,
        0x3C5949DB2AC072FC,
        0x3FEF91FF40374D01,
        0xBC67D03F4D3A9E4C,
        0x3FC5E44FCFA126F3,
        0xBC66F443063F89B6,
        0x3FEF874C2E1EECF6,
        0xBC8C6514E1332B16,
        0x3FC6E05DC05A4D4C,
        0xBBD32C5C8B81C940,
        0x3FEF7C1AFEFFDE24,
        0xBC78F55BC47540B1,
        0x3FC7DC102FBAF2B5,
        0x3C45AB50E23C97C3,
        0x3FEF706BDF9ECE1C,
        0xBC8698C80C36DCB4,
        0x3FC8D7632EFAA944,
        0xBC620FA262CBB953,
        0x3FEF643EFEB82ACD,
        0x3C76B00AC1FE28AC,
        0x3FC9D252D0CEC312,
        0x3C59C43D80B1137D,
        0x3FEF57948CFF6797,
        0x3C6E3A0D3E03B1D5,
        0x3FCACCDB297A0765,
        0xBC59883B57D6CDEB,
        0x3FEF4A6CBD1E3A79,
        0x3C813DF0EDAEBB57,
        0x3FCBC6F84EDC6199,
        0x3C69C1A56A7B0CAB,
        0x3FEF3CC7C3B3D16E,
        0xBC621A3AD28A3494,
        0x3FCCC0A6588289A3,
        0xBC6868D09BC87C6B,
        0x3FEF2EA5D753FFED,
        0x3C8CC4215F56D583,
        0x3FCDB9E15FB5A5D0,
        0xBC632E20D6CC6FC2,
        0x3FEF20073086649F,
        0x3C7B940416C1984B,
        0x3FCEB2A57F8AE5A3,
        0xBC60BE06AF572CEB,
        0x3FEF10EC09C5873B,
        0x3C8D9072762C1283,
        0x3FCFAAEED4F31577,
        0xBC615D88508E32B8,
        0x3FEF01549F7DEEA1,
        0x3C8D3C1E99E5CAFD,
        0x3FD0515CBF65155C,
        0xBC79B8C29DFD8EC8,
        0x3FEEF141300D2F26,
        0xBC82AA1B08DED372,
        0x3FD0CD00CEF36436,
        0xBC79FB0A0C93E2B5,
        0x3FEEE0B1FBC0F11C,
        0xBC4BFD2380BBC3B1,
        0x3FD14861AA94DDEB,
        0xBC6BE881B5B615A4,
        0x3FEECFA744D5EFA1,
        0xBC556D0A4AF541D0,
        0x3FD1C37D64C6B876,
        0x3C746076FE0DCFF5,
        0x3FEEBE214F76EFA8,
        0xBC802F9F12BA543E,
        0x3FD23E52111AAF36,
        0xBC74F080334EFF18,
        0x3FEEAC2061BBAF4F,
        0x3C62C1D53E94658D,
        0x3FD2B8DDC43EB49F,
        0x3C61553899F2D807,
        0x3FEE99A4C3A7CD83,
        0xBC82264B1BC53CE8,
        0x3FD3331E94049F87,
        0x3C7E0CB6B40C302C,
        0x3FEE86AEBF29A9ED,
        0x3C89397AFDBB58A7,
        0x3FD3AD129769D3D8,
        0x3C003D5504878398,
        0x3FEE733EA0193D40,
        0xBC86428B3546CE13,
        0x3FD426B7E69EE697,
        0xBC7F09C75705C59F,
        0x3FEE5F54B436E9D0,
        0x3C87EB0FD02FC8BC,
        0x3FD4A00C9B0F3D20,
        0x3C7823BA6BB08EAD,
        0x3FEE4AF14B2A449C,
        0xBC868CA02E8A6833,
        0x3FD5190ECF68A77A,
        0x3C7B357155EEF0F3,
        0x3FEE3614B680D6A5,
        0xBC727793AA015237,
        0x3FD591BC9FA2F597,
        0x3C67C74BAC3FE0CB,
        0x3FEE20BF49ACD6C1,
        0xBC5660AEC7EF636C,
        0x3FD60A1429078775,
        0x3C5B1FD80BA89133,
        0x3FEE0AF15A03DBCE,
        0x3C5FE8E702771AE6,
        0x3FD682138A38D7F7,
        0xBC7D889202444AAD,
        0x3FEDF4AB3EBD875E,
        0xBC8E2D8A7E6736C4,
        0x3FD6F9B8E33A0255,
        0x3C742BC14EE9DA0D,
        0x3FEDDDED50F228D6,
        0xBC6E80C8D42BA2BF,
        0x3FD7710255764214,
        0xBC66EAD7314BB6CE,
        0x3FEDC6B7EB995912,
        0x3C54B364776DCD35,
        0x3FD7E7EE03C86D4E,
        0xBC7B63BCDABF5AF2,
        0x3FEDAF0B6B888E83,
        0x3C8A249E2B5E5CEA,
        0x3FD85E7A12826949,
        0x3C78A40E9B5FACE0,
        0x3FED96E82F71A9DC,
        0x3C8FF61BD5D2039D,
        0x3FD8D4A4A774992F,
        0x3C744A02EA766326,
        0x3FED7E4E97E17B4A,
        0xBC63B770352BED94,
        0x3FD94A6BE9F546C5,
        0xBC769CE13E683F58,
        0x3FED653F073E4040,
        0xBC876236434BEC37,
        0x3FD9BFCE02E80510,
        0x3C709E39A320B0A4,
        0x3FED4BB9E1C619E0,
        0x3C8F34BB77858F61,
        0x3FDA34C91CC50CCA,
        0xBC5A310E3B50CECD,
        0x3FED31BF8D8D7C06,
        0x3C7E60DD3089CBDD,
        0x3FDAA95B63A09277,
        0xBC66293EB13C0381,
        0x3FED1750727D94F0,
        0x3C80D52B1EC1A48E,
        0x3FDB1D8305321617,
        0xBC7AE242CB99F519,
        0x3FECFC6CFA52AD9F,
        0x3C88B5B5508F2A0D,
        0x3FDB913E30DBAC43,
        0xBC7E38AD2F6C3FF1,
        0x3FECE115909A82E5,
        0x3C81F139BB31109A,
        0x3FDC048B17B140A3,
        0x3C619FE6757E9FA7,
        0x3FECC54AA2B2972E,
        0x3C64EE162BA83A98,
        0x3FDC7767EC7FD19E,
        0xBC5EB14D1A3D5826,
        0x3FECA90C9FC67D0B,
        0xBC646A81485E3462,
        0x3FDCE9D2E3D4A51F,
        0xBC62FC8A12DAE298,
        0x3FEC8C5BF8CE1A84,
        0x3C7AB3D1A1590123,
        0x3FDD5BCA34047661,
        0x3C728A44A75FC29C,
        0x3FEC6F39208BE53B,
        0xBC8741DBFBAADB42,
        0x3FDDCD4C15329C9A,
        0x3C70D4C6E171FD9A,
        0x3FEC51A48B8B175E,
        0xBC61BBB43B9AA880,
        0x3FDE3E56C1582A69,
        0xBC50A4821099F88F,
        0x3FEC339EB01DDD81,
        0xBC8CAAF5EE82C5C0,
        0x3FDEAEE8744B05F0,
        0xBC5789B43C9B027D,
        0x3FEC1528065B7D50,
        0xBC8892111312E828,
        0x3FDF1EFF6BC4F97B,
        0x3C717212F8A7525C,
        0x3FEBF641081E7536,
        0x3C8B7BD71628A9A1,
        0x3FDF8E99E76ABC97,
        0x3C59D950AF2D00A3,
        0x3FEBD6EA310294F5,
        0x3C731BBCC88C109D,
        0x3FDFFDB628D2F57A,
        0x3C6F4A992E905B6A,
        0x3FEBB723FE630F32,
        0x3C772BD2452D0A39,
        0x3FE0362939C69955,
        0xBC82D8CD78397B01,
        0x3FEB96EEEF58840E,
        0x3C545A3CC78FADE0,
        0x3FE06D3686946E5B,
        0x3C83F5AE4538FF1B,
        0x3FEB764B84B704C2,
        0xBC8F5848C21B389B,
        0x3FE0A4021E9E1001,
        0xBC86F643A13914F6,
        0x3FEB553A410C104E,
        0x3C58FF7947027A16,
        0x3FE0DA8B26B5672E,
        0xBC8A58DEF0BEE909,
        0x3FEB33BBA89C8948,
        0x3C8EA6A51D1F6CA9,
        0x3FE110D0C4B69C3B,
        0x3C8D918998809981,
        0x3FEB11D04162A4C6,
        0x3C71DD561EFBC0C2,
        0x3FE146D21F8B7F82,
        0x3C7BF9535E2739A8,
        0x3FEAEF78930BD275,
        0xBC7F836279746F94,
        0x3FE17C8E5F2EEDB0,
        0x3C635E57102E2488,
        0x3FEACCB526F69DE5,
        0x3C88FB6A8DD6B6CC,
        0x3FE1B204ACB02FDD,
        0xBC5F190C70CBB5FF,
        0x3FEAA98688308913,
        0xBC0B83D607CD5070,
        0x3FE1E7343236574C,
        0x3C722A3FA4F41D5A,
        0x3FEA85ED4373E02D,
        0x3C69BE06385EC792,
        0x3FE21C1C1B0394CF,
        0x3C5E5B324B23AA31,
        0x3FEA61E9E72586AF,
        0x3C858330E2FD453F,
        0x3FE250BB93788BBB,
        0x3C7EA3D02457BCCE,
        0x3FEA3D7D0352BDCF,
        0xBC868DBAECA19669,
        0x3FE28511C917A067,
        0xBC801DF1D9A16B70,
        0x3FEA18A729AEE445,
        0x3C395E25736C0358,
        0x3FE2B91DEA88421E,
        0xBC8FA371DB216AB0,
        0x3FE9F368ED912F85,
        0xBC81D200C5791606,
        0x3FE2ECDF279A3082,
        0x3C8D3557E0E7E37E,
        0x3FE9CDC2E3F25E5C,
        0x3C83F99112993F62,
        0x3FE32054B148BC4F,
        0x3C8F6B42095A135B,
        0x3FE9A7B5A36A6514,
        0x3C8722CFCC9FA7A9,
        0x3FE3537DB9BE0367,
        0x3C6B327E7AF040F0,
        0x3FE98141C42E1310,
        0x3C8D1FF80488F08D,
        0x3FE386597456282B,
        0xBC710FADA93B07A8,
        0x3FE95A67E00CB1FD,
        0xBC80BEFDA21F862D,
        0x3FE3B8E715A2840A,
        0xBC797653A7D2F07B,
        0x3FE93328926D9E92,
        0xBC8BB77003600CDA,
        0x3FE3EB25D36CD53A,
        0xBC5BE570E1570FC0,
        0x3FE90B84784DDAF7,
        0xBC70FEB10AB93B87,
        0x3FE41D14E4BA6790,
        0x3C84608FD287ECF5,
        0x3FE8E37C303D9AD1,
        0xBC6463A4B53D4BF8,
        0x3FE44EB381CF386B,
        0xBC83ED6C1E6A5505,
        0x3FE8BB105A5DC900,
        0x3C8863E03E9474C1,
        0x3FE48000E431159F,
        0xBC8B194A7463ED10,
        0x3FE89241985D871F,
        0x3C8C48D9C413ED84,
        0x3FE4B0FC46AAB761,
        0x3C20DA05738CC59A,
        0x3FE869108D77A6C6,
        0x3C7338FFE2BFE9DD,
        0x3FE4E1A4E54ED51B,
        0xBC8A492F89B7C76A,
        0x3FE83F7DDE701CA0,
        0xBC4152CF609BC6E8,
        0x3FE511F9FD7B351C,
        0xBC85C0E861C48831,
        0x3FE8158A31916D5D,
        0xBC6DE8B90B8228DE,
        0x3FE541FACDDBB724,
        0x3C7232C28520D391,
        0x3FE7EB362EAA1488,
        0x3C5A1D65A4A5959F,
        0x3FE571A6966D59B3,
        0x3C5C843B4D0FB198,
        0x3FE7C0827F09E54F,
        0xBC6C73D6D72AEE68,
        0x3FE5A0FC98813A12,
        0xBC8D82E2B7D4227B,
        0x3FE7956FCD7F6543,
        0xBC8AB276E9D45AE4,
        0x3FE5CFFC16BF8F0D,
        0x3C896CB370EB578A,
        0x3FE769FEC655211F,
        0xBC6827D5CF8C68C5,
        0x3FE5FEA4552A9E57,
        0x3C80B6CEF7EE20B7,
        0x3FE73E30174EFBA1,
        0xBC65D3AE3D94AD5F,
        0x3FE62CF49921AC79,
        0xBC8EDD9855B6241A,
        0x3FE712046FA77678,
        0x3C8425B0A5029C81,
        0x3FE65AEC2963E755,
        0x3C8126F96B71053C,
        0x3FE6E57C800CF55E,
        0x3C860286DEDBD0A6,
        0x3FE6888A4E134B2F,
        0xBC86B7D37644D5E6,
        0x3FE6B898FA9EFB5D,
        0x3C715AC786CCF4B2,
        0x3FE6B5CE50B7821A,
        0xBC65D5158F702E0F,
        0x3FE68B5A92EB6253,
        0xBC89A91AD985F89C,
        0x3FE6E2B77C40BDE1,
        0xBC70E729857FAD53,
        0x3FE65DC1FDEB8CBA,
        0xBC597C1B47337C77,
        0x3FE70F451D0A8C40,
        0x3C697EDE3885770D,
        0x3FE62FCFF20191C7,
        0x3C6D9143895756EF,
        0x3FE73B7680DEA578,
        0xBC72248306DC12A2,
        0x3FE6018526F563DF,
        0x3C846CA5E0E432D0,
        0x3FE7674AF6F7B524,
        0x3C7E9D3F94AC84A8,
        0x3FE5D2E255F1F17A,
        0x3C80314104C8892B,
        0x3FE792C1D0041D52,
        0xBC8ABF05EEB354EB,
        0x3FE5A3E839824077,
        0x3C8428AA2759BE62,
        0x3FE7BDDA5E28B3C2,
        0x3C4AD1197CCD0393,
        0x3FE574978D8E83F2,
        0x3C8F4714AF282D23,
        0x3FE7E893F5037959,
        0x3C80EEFBAA650C4C,
        0x3FE544F10F592CA5,
        0xBC8E7AE8E6C7A62F,
        0x3FE812EDE9AE4BA4,
        0xBC87830ADF402DDA,
        0x3FE514F57D7BF3DA,
        0x3C747A108073C259,
    ],
    dtype=np.uint64,
).view(np.float64)


@njit(cache=True, inline="always", error_model="numpy")
def _do_sin_cos(u: float, du: float) -> tuple[float, float]:
    """glibc's do_sin(u, du) and do_cos(u, du) for |u| < 0.855, both branches of do_sin computed.

    u + du is the argument, du a correction below u's last bit (+0.0 for x itself).
    """
    au = abs(u)
    hi = (_BIG + au) - _BIG
    # clamped before the conversion (NaN included: the comparison is false), so a lane
    # outside the range converts a small number and reads a valid row
    k = 4 * int((hi if hi < _LAST_ROW else _LAST_ROW) * 128.0)
    sn = _TABLE[k]
    ssn = _TABLE[k + 1]
    cs = _TABLE[k + 2]
    ccs = _TABLE[k + 3]
    r = au - hi
    # do_sin for |u| < 0.126: TAYLOR_SIN(u * u, u, du)
    xx = u * u
    p = fma(xx, _S5, _S4)
    p = fma(xx, p, _S3)
    p = fma(xx, p, _S2)
    p = fma(xx, p, _S1)
    p = fma(u, p, -0.5 * du)
    sin_taylor = u + fma(xx, p, du)
    # do_sin from the table
    dx = du if u > 0.0 else -du
    rr = r * r
    s = fma(rr * r, fma(rr, _SN5, _SN3), dx) + r
    c = fma(dx, r, rr * fma(fma(rr, _CS6, _CS4), rr, _CS2))
    sin_table = math.copysign(fma(s, cs, fma(-c, sn, fma(s, ccs, ssn))) + sn, u)
    # do_cos from the table
    r = r + (-du if u < 0.0 else du)
    xx = r * r
    s = fma(r * xx, fma(xx, _SN5, _SN3), r)
    c = xx * fma(fma(xx, _CS6, _CS4), xx, _CS2)
    cos = fma(-s, sn, fma(-c, cs, fma(-ssn, s, ccs))) + cs
    return (sin_taylor if au < _TAYLOR_LIMIT else sin_table), cos


@njit(cache=True, inline="always", error_model="numpy")
def sincos(x: float) -> tuple[float, float, bool]:
    """(sin x, cos x, exact): the simulator's values wherever ``exact`` (|x| < 0.855).

    glibc's first path, do_sin(x, 0) and do_cos(x, 0), with both of do_sin's branches
    computed and one selected, so that a loop over this function vectorises. Where
    ``exact`` is False the values mean nothing, and the caller takes ``sin_cos``'s.
    """
    sin, cos = _do_sin_cos(x, 0.0)
    if abs(x) < _TINY_LIMIT:
        sin = x
        cos = 1.0
    return sin, cos, abs(x) < _TABLE_LIMIT


@njit(cache=True, inline="always", error_model="numpy")
def wide_sin_cos(x: float) -> tuple[float, float]:
    """(sin x, cos x) for |x| >= 0.855: glibc's second and third paths, libm's beyond them.

    Scalar, with glibc's branches. Branch-free in ``sincos``, the second path made the
    vectorised kernel 34% slower and both 46%, for the few stage angles that need them:
    every lane then carries a correction term, and the table row depends on the reduced
    argument, whose whole computation LLVM then repeats lane by lane to address the table.
    """
    ax = abs(x)
    if ax < _HALF_PI_LIMIT:
        # pi/2 - |x| = a + da
        y = _HP0 - ax
        a = y + _HP1
        da = (y - a) + _HP1
        sin, cos = _do_sin_cos(a, da)
        return math.copysign(cos, x), sin
    if not ax < _REDUCE_LIMIT:  # NaN included
        return math.sin(x), math.cos(x)
    # reduce_sincos: x - n pi/2 = b + db
    t = fma(x, _HPINV, _TOINT)
    xn = t - _TOINT
    y = fma(-xn, _MP2, fma(-xn, _MP1, x))
    t2 = fma(-xn, _PP3, y)
    db = fma(-xn, _PP3, y - t2)
    b = fma(-xn, _PP4, t2)
    db = db + fma(-xn, _PP4, t2 - b)
    n = int(xn) & 3  # glibc reads n & 3 from t's low bits: the same number
    if n == 1 or n == 2:
        b = -b
        db = -db
    sin, cos = _do_sin_cos(b, db)
    if n & 2:
        cos = -cos
    if n & 1:
        return cos, sin
    return sin, cos


@njit(cache=True, inline="always", error_model="numpy")
def sin_cos(x: float) -> tuple[float, float]:
    """The simulator's (sin x, cos x) for any x: the transcription in its range, libm's outside."""
    sin, cos, exact = sincos(x)
    if exact:
        return sin, cos
    return wide_sin_cos(x)


@njit(cache=True, error_model="numpy")
def _both(xs: np.ndarray):
    ours = np.empty((xs.size, 2))
    libm = np.empty((xs.size, 2))
    exact = np.empty(xs.size, dtype=np.bool_)
    for j in range(xs.size):
        ours[j, 0], ours[j, 1] = sin_cos(xs[j])
        exact[j] = abs(xs[j]) < _REDUCE_LIMIT
        libm[j, 0] = math.sin(xs[j])
        libm[j, 1] = math.cos(xs[j])
    return ours, libm, exact


def _with_neighbours(xs: np.ndarray) -> np.ndarray:
    xs = np.asarray(xs, dtype=np.float64)
    return np.concatenate([xs, np.nextafter(xs, -np.inf), np.nextafter(xs, np.inf)])


def check_arguments() -> np.ndarray:
    """Arguments that exercise every path, branch and table row, with both signs.

    Grids over each path, the table rows' edges, each path's ends, tiny values,
    multiples of pi/2 (where the reduced argument is smallest) and of pi/4 (where n
    changes), each with its neighbouring doubles.
    """
    edges = np.arange(110) / 128.0 + 1.0 / 256.0
    ends = [2.0**-27, 0.126, _TABLE_LIMIT, _HALF_PI_LIMIT, _REDUCE_LIMIT]
    ends += [math.pi / 2 - 0.126, math.pi / 2 + 0.126]
    k = np.concatenate([np.arange(1.0, 257.0), np.geomspace(257.0, 6.7e7, 300).round()])
    xs = np.concatenate(
        [
            np.linspace(0.0, 0.86, 20_001),
            np.linspace(0.85, 2.43, 20_001),
            np.linspace(2.42, 40.0, 20_001),
            np.geomspace(40.0, _REDUCE_LIMIT, 20_001),
            _with_neighbours(np.concatenate([edges, ends, k * (math.pi / 2), k * (math.pi / 4)])),
            [0.0, 5e-324, 1e-300],
        ]
    )
    xs = xs[xs < _REDUCE_LIMIT]
    return np.concatenate([xs, -xs])


@functools.cache
def matches_libm() -> bool:
    """Whether the transcription (``sin_cos``) equals this machine's libm bit for bit in its range.

    Only a diagnostic: no kernel depends on it. Checked on ``check_arguments()``.
    """
    ours, libm, exact = _both(check_arguments())
    return bool(np.array_equal(ours[exact].view(np.uint64), libm[exact].view(np.uint64)))
